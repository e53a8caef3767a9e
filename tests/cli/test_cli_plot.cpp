// magcal calibrate/heading --plot: the SVG is well formed, has the expected
// series and legends, renders to a PNG (rsvg-convert, when installed), changes
// no other output, is small for a long log, and is all-or-nothing with the
// other outputs. Also: no progress bytes when stderr is not a terminal, and
// --quiet.
#include "cli_support.hpp"
#include "xml_check.hpp"

#include <catch2/catch.hpp>

namespace fs = std::filesystem;
using magcal::test::CliRun;
using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

#ifdef MAGCAL_CLI

namespace {

std::string sample_log() { return (magcal::test::source_dir() / "data/samples/dangling_walk.csv").string(); }

bool have_rsvg() { return std::system("command -v rsvg-convert >/dev/null 2>&1") == 0; }

/// Renders `svg` to `png` with rsvg-convert and checks the PNG: signature, size,
/// and the IHDR width equal to the SVG's. Skips (WARN) without rsvg-convert.
void check_renders(const fs::path& svg, const fs::path& png, int width_px) {
  if (!have_rsvg()) {
    WARN("rsvg-convert not found: PNG rendering of " << svg << " not checked");
    return;
  }
  const std::string cmd = "rsvg-convert -o '" + png.string() + "' '" + svg.string() + "' 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const std::string p = slurp(png);
  REQUIRE(p.size() > 5000);
  CHECK(p.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);
  REQUIRE(p.compare(12, 4, "IHDR") == 0);
  const auto byte = [&](std::size_t i) { return static_cast<unsigned>(static_cast<unsigned char>(p[i])); };
  const unsigned w = (byte(16) << 24) | (byte(17) << 16) | (byte(18) << 8) | byte(19);
  const unsigned h = (byte(20) << 24) | (byte(21) << 16) | (byte(22) << 8) | byte(23);
  CHECK(w == static_cast<unsigned>(width_px));
  CHECK(h > 300);
}

}  // namespace

TEST_CASE("magcal calibrate --plot: coverage, residuals, field vs model, well formed, renders", "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_calibrate");
  const std::string base = "calibrate " + sample_log() + " -o " + (d / "a.json").string();
  const CliRun plain = run_cli(base);
  REQUIRE(plain.code == 0);
  const CliRun with = run_cli("calibrate " + sample_log() + " -o " + (d / "b.json").string() + " --plot " +
                              (d / "report.svg").string());
  REQUIRE(with.code == 0);
  // The plot changes no other output (the report names its own output file).
  CHECK(slurp(d / "a.json") == slurp(d / "b.json"));
  std::string out_b = with.out;
  for (std::size_t at; (at = out_b.find("b.json")) != std::string::npos;) out_b.replace(at, 6, "a.json");
  CHECK(out_b == plain.out);
  CHECK(with.err == plain.err);

  const std::string svg = slurp(d / "report.svg");
  INFO(svg.substr(0, 1500));
  CHECK(magcal::test::xml_problem(svg) == "");
  for (const char* label :
       {"data-label=\"heading\"", "data-label=\"pitch\"", "data-label=\"roll\"", "data-label=\"x (forward)\"",
        "data-label=\"y (right)\"", "data-label=\"z (down)\"", "data-label=\"calibrated |h|\"",
        "data-label=\"model F\"", "data-label=\"calibrated\"", "data-label=\"model\"", ">pitch range<",
        ">roll needed<", "heading span ", "° required", ">residual (µT)<", ">inclination (deg)<", ">time (s)<",
        "dangling_walk.csv (3000 records)", "fit "})
    CHECK(svg.find(label) != std::string::npos);
  CHECK(svg.find("no data") == std::string::npos);
  check_renders(d / "report.svg", d / "report.png", 1000);
}

TEST_CASE("magcal calibrate --plot is written when rejected, with the failing span", "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_rejected");
  const CliRun r = run_cli("calibrate " + sample_log() + " -o " + (d / "p.json").string() +
                           " --min-heading-span 359 --plot " + (d / "r.svg").string());
  CHECK(r.code != 0);
  CHECK_FALSE(fs::exists(d / "p.json"));
  const std::string svg = slurp(d / "r.svg");
  CHECK(magcal::test::xml_problem(svg) == "");
  CHECK(svg.find("&lt; 359° required (too small)") != std::string::npos);
  CHECK(svg.find("REJECTED") != std::string::npos);
}

TEST_CASE("magcal heading --plot: headings and error panel, trace unchanged, renders", "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_heading");
  REQUIRE(run_cli("calibrate " + sample_log() + " -o " + (d / "params.json").string()).code == 0);
  const std::string base = "heading " + sample_log() + " --params " + (d / "params.json").string();
  const CliRun plain = run_cli(base + " -o " + (d / "a.csv").string());
  const CliRun with = run_cli(base + " -o " + (d / "b.csv").string() + " --plot " + (d / "trace.svg").string());
  REQUIRE(plain.code == 0);
  REQUIRE(with.code == 0);
  CHECK(slurp(d / "a.csv") == slurp(d / "b.csv"));
  std::string out_b = with.out;
  for (std::size_t at; (at = out_b.find("b.csv")) != std::string::npos;) out_b.replace(at, 5, "a.csv");
  CHECK(out_b == plain.out);
  CHECK(with.err == plain.err);

  const std::string svg = slurp(d / "trace.svg");
  CHECK(magcal::test::xml_problem(svg) == "");
  for (const char* label :
       {"data-label=\"reference\"", "data-label=\"raw\"", "data-label=\"calibrated\"",
        "data-label=\"raw − reference\"", "data-label=\"calibrated − reference\"", ">heading (deg)<",
        ">error (deg)<", "wrapped to ±180°", ">reference<", ">calibrated − reference<"})
    CHECK(svg.find(label) != std::string::npos);
  check_renders(d / "trace.svg", d / "trace.png", 1000);
}

TEST_CASE("magcal heading --plot: a long log gives a small SVG", "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_long");
  // 60 000 rows (200 s at 300 Hz).
  REQUIRE(run_cli("simulate --scenario dangling --seed 3 --duration-s 200 --rate-hz 300 -o " +
                  (d / "long.csv").string())
              .code == 0);
  REQUIRE(run_cli("calibrate " + (d / "long.csv").string() + " -o " + (d / "p.json").string() + " --quiet").code ==
          0);
  const CliRun r = run_cli("heading " + (d / "long.csv").string() + " --params " + (d / "p.json").string() +
                           " -o " + (d / "t.csv").string() + " --plot " + (d / "t.svg").string() + " --quiet");
  REQUIRE(r.code == 0);
  CHECK(r.out.empty());  // --quiet: no statistics table
  CHECK(r.err.empty());
  const auto log_size = fs::file_size(d / "long.csv");
  const auto svg_size = fs::file_size(d / "t.svg");
  INFO("log " << log_size << " B, svg " << svg_size << " B");
  CHECK(log_size > 8'000'000u);
  CHECK(svg_size < 300'000u);  // bounded by the plot width, not the log
  CHECK(magcal::test::xml_problem(slurp(d / "t.svg")) == "");
}

TEST_CASE("magcal heading and calibrate --plot: all-or-nothing with the other outputs", "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_atomic");
  REQUIRE(run_cli("calibrate " + sample_log() + " -o " + (d / "params.json").string()).code == 0);
  const std::string bad = (d / "no-such-dir" / "x.svg").string();
  const CliRun h = run_cli("heading " + sample_log() + " --params " + (d / "params.json").string() + " -o " +
                           (d / "trace.csv").string() + " --plot " + bad);
  CHECK(h.code != 0);
  CHECK(h.err.find("cannot write") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "trace.csv"));
  const CliRun c = run_cli("calibrate " + sample_log() + " -o " + (d / "p2.json").string() + " --plot " + bad);
  CHECK(c.code != 0);
  CHECK_FALSE(fs::exists(d / "p2.json"));
  for (const auto& e : fs::directory_iterator(d)) CHECK(e.path().filename().string().find("magcal-tmp") == std::string::npos);
}

TEST_CASE("progress: nothing on stderr when it is not a terminal, --quiet silences the chatter", "[cli][progress]") {
  const fs::path d = fresh_dir("cli_progress");
  const CliRun c = run_cli("calibrate " + sample_log() + " -o " + (d / "p.json").string());
  REQUIRE(c.code == 0);
  CHECK(c.err.empty());  // no progress bytes: stderr is a file here
  const CliRun q = run_cli("calibrate " + sample_log() + " -o " + (d / "q.json").string() + " --quiet");
  REQUIRE(q.code == 0);
  CHECK(q.out.empty());
  CHECK(q.err.empty());
  CHECK(slurp(d / "p.json") == slurp(d / "q.json"));

  // heading -o -: the statistics go to stderr, and they are all that is there.
  const CliRun h = run_cli("heading " + sample_log() + " --params " + (d / "p.json").string() + " -o -");
  REQUIRE(h.code == 0);
  CHECK(h.err.rfind("magcal heading: ", 0) == 0);
  CHECK(h.err.find('\r') == std::string::npos);
  CHECK(h.err.find('%') == std::string::npos);
  const CliRun hq = run_cli("heading " + sample_log() + " --params " + (d / "p.json").string() + " -o - --quiet");
  REQUIRE(hq.code == 0);
  CHECK(hq.err.empty());
  CHECK(hq.out == h.out);  // the trace itself is unchanged

  const CliRun m = run_cli("monitor " + sample_log() + " -o " + (d / "ev.jsonl").string() + " --quiet");
  REQUIRE(m.code == 0);
  CHECK(m.err.empty());
  CHECK(m.out.empty());
  const CliRun mv = run_cli("monitor " + sample_log() + " -o " + (d / "ev2.jsonl").string());
  REQUIRE(mv.code == 0);
  CHECK(mv.err.rfind("magcal monitor: ", 0) == 0);
  CHECK(mv.err.find('\r') == std::string::npos);
  CHECK(slurp(d / "ev.jsonl") == slurp(d / "ev2.jsonl"));
}

TEST_CASE("progress: drawn and cleared on a terminal (script(1) pseudo-terminal)", "[cli][progress]") {
  if (std::system("command -v script >/dev/null 2>&1") != 0) {
    WARN("script(1) not found: progress on a terminal not checked");
    return;
  }
  const fs::path d = fresh_dir("cli_progress_tty");
  // 60 000 rows: long enough (three passes) for at least one redraw after 100 ms on any machine we run on;
  // if it is faster, nothing is drawn and only the no-garbage checks apply.
  REQUIRE(run_cli("simulate --scenario dangling --seed 5 --duration-s 120 --rate-hz 500 -o " +
                  (d / "l.csv").string())
              .code == 0);
  const std::string inner = std::string("'") + MAGCAL_CLI + "' calibrate " + (d / "l.csv").string() + " -o " +
                            (d / "p.json").string() + " --plot " + (d / "p.svg").string() + " >/dev/null";
  const std::string cmd = "script -qec \"" + inner + "\" /dev/null > '" + (d / "tty.txt").string() + "' 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const std::string tty = slurp(d / "tty.txt");
  INFO(tty);
  if (tty.find("calibrate [") == std::string::npos) {
    WARN("the run was too fast for a redraw (first one after 100 ms): progress drawing not observed");
  } else {
    CHECK(tty.find("%") != std::string::npos);
    CHECK(tty.find("/s") != std::string::npos);
    // The line is cleared at the end: the output ends with CR, blanks, CR.
    const std::size_t last = tty.find_last_not_of("\r\n ");
    CHECK(tty.substr(last + 1).find('\r') != std::string::npos);
  }
  const std::string q = "script -qec \"" + inner + " --quiet\" /dev/null > '" + (d / "ttyq.txt").string() + "' 2>&1";
  REQUIRE(std::system(q.c_str()) == 0);
  CHECK(slurp(d / "ttyq.txt").find("calibrate [") == std::string::npos);
}

#endif
