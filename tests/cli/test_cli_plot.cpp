// magcal calibrate/heading/monitor --plot: the SVG is well formed, has the
// expected series and legends, renders to a PNG (rsvg-convert, when installed),
// changes no other output (but the "wrote plot: PATH" line), is small for a long
// log, and is all-or-nothing with the other outputs. Also: no progress bytes when stderr is not a terminal, and
// --quiet.
#include "cli_support.hpp"
#include "xml_check.hpp"

#include <catch2/catch.hpp>

#include <fstream>
#include <sstream>
#include <vector>

namespace fs = std::filesystem;
using magcal::test::CliRun;
using magcal::test::fresh_dir;
using magcal::test::run_cli;
using magcal::test::slurp;

#ifdef MAGCAL_CLI

namespace {

using magcal::test::sample_log;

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

/// `out` without its "wrote plot: PATH" line, which must be there exactly once.
std::string without_plot_line(const std::string& out, const fs::path& plot) {
  const std::string line = "wrote plot: " + plot.string() + "\n";
  const std::size_t at = out.find(line);
  CHECK(at != std::string::npos);
  if (at == std::string::npos) return out;
  CHECK(out.find(line, at + 1) == std::string::npos);
  return out.substr(0, at) + out.substr(at + line.size());
}

using magcal::test::count_of;

}  // namespace

TEST_CASE("magcal calibrate --plot: coverage, residuals, field vs model, well formed, renders", "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_calibrate");
  const std::string base = "calibrate " + sample_log() + " -o " + (d / "a.json").string();
  const CliRun plain = run_cli(base);
  REQUIRE(plain.code == 0);
  const CliRun with = run_cli("calibrate " + sample_log() + " -o " + (d / "b.json").string() + " --plot " +
                              (d / "report.svg").string());
  REQUIRE(with.code == 0);
  // The plot changes no other output (the report names its own output file and the plot).
  CHECK(slurp(d / "a.json") == slurp(d / "b.json"));
  std::string out_b = without_plot_line(with.out, d / "report.svg");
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
        "dangling_walk.csv (3000 records)", "fit ",
        // The field view: four projections of raw and calibrated readings against the model circle.
        "data-scatter=\"body x–y\"", "data-scatter=\"body x–z\"", "data-scatter=\"body y–z\"",
        "data-scatter=\"levelled (reference tilt)\"", "data-label=\"model |h|\"", "data-label=\"model H\"",
        "|h| = 55.2 µT"})
    CHECK(svg.find(label) != std::string::npos);
  CHECK(count_of(svg, "<g data-scatter=") == 4);
  CHECK(count_of(svg, "<g data-label=\"raw\">") == 4);
  CHECK(svg.find("no data") == std::string::npos);
  // Every row of the sample has a reference heading: no shaded span, no legend entry for it.
  CHECK(svg.find("no reference heading") == std::string::npos);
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
  std::string out_b = without_plot_line(with.out, d / "trace.svg");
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
  // No row excluded: no shaded spans.
  CHECK(svg.find("data-xbands") == std::string::npos);
  // The reference is drawn first (under), large and pale; calibrated last, small, opaque.
  const std::size_t ref_at = svg.find("<g data-label=\"reference\">"), raw_at = svg.find("<g data-label=\"raw\">"),
                    cal_at = svg.find("<g data-label=\"calibrated\">");
  REQUIRE(cal_at != std::string::npos);
  CHECK(ref_at < raw_at);
  CHECK(raw_at < cal_at);
  CHECK(svg.find("fill-opacity=\"0.25\"", ref_at) < raw_at);
  CHECK(svg.find("h6v6h-6z", ref_at) < raw_at);
  CHECK(svg.find("h2v2h-2z", cal_at) != std::string::npos);
  check_renders(d / "trace.svg", d / "trace.png", 1000);
}

TEST_CASE("magcal heading --plot: rows left out by --max-abs-pitch and rows without a reference heading are shaded",
          "[cli][plot]") {
  const fs::path d = fresh_dir("cli_plot_excluded");
  REQUIRE(run_cli("calibrate " + sample_log() + " -o " + (d / "params.json").string() + " --quiet").code == 0);
  // A copy of the sample without its quaternion and with the reference heading blanked on rows 1000..1499:
  // those rows have only a tilt (docs/log-format.md).
  std::istringstream in(slurp(sample_log()));
  std::ofstream out(d / "gap.csv");
  std::string line;
  std::getline(in, line);
  const std::size_t qcol = line.find(",qw");
  REQUIRE(qcol != std::string::npos);
  out << line.substr(0, qcol) << "\n";
  for (int row = 0; std::getline(in, line); ++row) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (row >= 1000 && row < 1500) f[4].clear();  // heading_deg
    for (std::size_t i = 0; i < 11; ++i) out << (i ? "," : "") << f[i];
    out << "\n";
  }
  out.close();
  const CliRun r = run_cli("heading " + (d / "gap.csv").string() + " --params " + (d / "params.json").string() +
                           " -o " + (d / "t.csv").string() + " --max-abs-pitch 8 --summary " +
                           (d / "s.json").string() + " --plot " + (d / "t.svg").string());
  REQUIRE(r.code == 0);
  CHECK(r.out.find("wrote plot: " + (d / "t.svg").string() + "\n") != std::string::npos);
  const std::string svg = slurp(d / "t.svg");
  CHECK(magcal::test::xml_problem(svg) == "");
  const std::string summary = slurp(d / "s.json");
  // The excluded count of the summary is the one written in the figure.
  const std::size_t at = summary.find("\"rows_excluded_pitch\": ");
  REQUIRE(at != std::string::npos);
  const long excluded = std::stol(summary.substr(at + 23));
  CHECK(excluded > 100);  // the sample swings ±10° in pitch
  CHECK(svg.find(std::to_string(excluded) + " rows shaded grey: |pitch| &gt; 8° (not in the statistics)") !=
        std::string::npos);
  // Both panels: one group of spans for each kind, with a legend entry.
  CHECK(count_of(svg, "data-xbands=\"|pitch| &gt; 8° (not in the statistics)\"") == 2);
  CHECK(count_of(svg, "data-xbands=\"no reference heading\"") == 2);
  CHECK(count_of(svg, ">no reference heading<") == 2);
  // The tilt-only rows 1000..1499 (20.00 s .. 29.98 s at 50 Hz) are one span of each panel: one rect after the group.
  const std::size_t g = svg.find("data-xbands=\"no reference heading\"");
  const std::size_t end = svg.find("</g>", g);
  CHECK(count_of(svg.substr(g, end - g), "<rect ") == 1);
  check_renders(d / "t.svg", d / "t.png", 1000);
}

TEST_CASE("magcal monitor --plot: deviation and events on a time axis, atomic, other outputs unchanged",
          "[cli][plot][monitor]") {
  const fs::path d = fresh_dir("cli_plot_monitor");
  const CliRun plain = run_cli("monitor " + sample_log() + " -o " + (d / "a.jsonl").string() + " --trace " +
                               (d / "a.csv").string());
  const CliRun with = run_cli("monitor " + sample_log() + " -o " + (d / "b.jsonl").string() + " --trace " +
                              (d / "b.csv").string() + " --plot " + (d / "m.svg").string());
  REQUIRE(plain.code == 0);
  REQUIRE(with.code == 0);
  CHECK(slurp(d / "a.jsonl") == slurp(d / "b.jsonl"));
  CHECK(slurp(d / "a.csv") == slurp(d / "b.csv"));
  CHECK(without_plot_line(with.err, d / "m.svg") == plain.err);
  const std::string events = slurp(d / "a.jsonl");
  const std::size_t n_events = count_of(events, "\n");
  REQUIRE(n_events >= 1);
  REQUIRE(events.find("\"event\":\"calibrated\"") != std::string::npos);
  const std::string svg = slurp(d / "m.svg");
  CHECK(magcal::test::xml_problem(svg) == "");
  for (const char* label : {"data-label=\"calibrated − reference\"", "data-label=\"raw − reference\"",
                            "data-vlines=\"calibrated\"", ">calibrated<", ">deviation (deg)<", ">time (s)<",
                            "data-xbands=\"uncalibrated\"", ">uncalibrated<", "final state monitoring"})
    CHECK(svg.find(label) != std::string::npos);
  // One vertical line per event.
  std::size_t lines = 0;
  for (std::size_t g = svg.find("<g data-vlines="); g != std::string::npos; g = svg.find("<g data-vlines=", g + 1))
    lines += count_of(svg.substr(g, svg.find("</g>", g) - g), "<line ");
  CHECK(lines == n_events);
  CHECK(svg.find(std::to_string(n_events) + " events") != std::string::npos);
  check_renders(d / "m.svg", d / "m.png", 1000);

  // --quiet: no line; an unwritable plot fails before the replay and leaves no trace.
  const CliRun q = run_cli("monitor " + sample_log() + " -o " + (d / "q.jsonl").string() + " --quiet --plot " +
                           (d / "q.svg").string());
  REQUIRE(q.code == 0);
  CHECK(q.err.empty());
  CHECK(slurp(d / "q.svg") == svg);  // the same figure (its subtitle names the log, not the outputs)
  const CliRun bad = run_cli("monitor " + sample_log() + " -o " + (d / "c.jsonl").string() + " --trace " +
                             (d / "c.csv").string() + " --plot " + (d / "no-such-dir" / "m.svg").string());
  CHECK(bad.code != 0);
  CHECK(bad.err.find("cannot write") != std::string::npos);
  CHECK_FALSE(fs::exists(d / "c.csv"));
  CHECK_FALSE(fs::exists(d / "c.jsonl"));
  const CliRun same = run_cli("monitor " + sample_log() + " -o " + (d / "e.jsonl").string() + " --plot " +
                              (d / "e.jsonl").string());
  CHECK(same.code != 0);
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
