// convert-model: re-converting the raw files reproduces the committed models
// byte for byte; malformed input is rejected with file:line:column.
#include "test_support.hpp"

#include "errors.hpp"
#include "model_convert.hpp"

#include <magcal/reference_field.hpp>

#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;
using namespace magcal::cli;

namespace {

// The whole file; the test fails if it cannot be read.
std::string slurp_checked(const fs::path& p) {
  REQUIRE(std::ifstream(p, std::ios::binary));
  return magcal::test::slurp(p);
}

fs::path data_dir() { return magcal::test::source_dir() / "data" / "magnetic"; }

std::string convert_error(const std::string& text, const std::string& file_name) {
  const fs::path p = magcal::test::tmp_dir() / file_name;
  std::ofstream(p, std::ios::binary) << text;
  ConvertOptions o;
  o.name = "bad";
  try {
    (void)read_model_source(p.string(), o);
  } catch (const InputError& e) {
    return e.located().substr(p.string().size());
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("Re-converting the raw files gives the committed models byte for byte", "[model_convert]") {
  const fs::path out = magcal::test::tmp_dir() / "reconvert";
  fs::create_directories(out);
  for (const auto& [raw, name] : {std::pair<std::string, std::string>{"WMM2025.COF", "wmm2025"},
                                  std::pair<std::string, std::string>{"IGRF14.shc", "igrf14"}}) {
    ConvertOptions o;
    o.name = name;
    const ConvertedModel m = read_model_source((data_dir() / "raw" / raw).string(), o);
    const std::string wmm = (out / (name + ".wmm")).string();
    write_geographiclib_model(m, wmm);
    INFO(name);
    CHECK(slurp_checked(wmm) == slurp_checked(data_dir() / (name + ".wmm")));
    CHECK(slurp_checked(wmm + ".cof") == slurp_checked(data_dir() / (name + ".wmm.cof")));
    CHECK(!fs::exists(wmm + ".tmp"));
    // and GeographicLib reads the fresh copy
    CHECK(magcal::ReferenceField::load(wmm, {}).name() == name);
  }
}

TEST_CASE("Converted models have the documented structure", "[model_convert]") {
  ConvertOptions o;
  o.name = "igrf14";
  const ConvertedModel igrf = read_model_source((data_dir() / "raw" / "IGRF14.shc").string(), o);
  REQUIRE(igrf.models.size() == 26);
  CHECK(igrf.epoch == 1900.0);
  CHECK(igrf.delta_epoch == 5.0);
  CHECK(igrf.models[0].degree == 10);   // 1900
  CHECK(igrf.models[19].degree == 10);  // 1995
  CHECK(igrf.models[20].degree == 13);  // 2000
  CHECK(igrf.models[25].degree == 13);  // 2025
  CHECK(igrf.rate.degree == 8);         // IGRF SV is given to degree 8
  CHECK(igrf.models[25].g[0] == 0.0);   // C_00
  // g_1^0 at 2025 and its SV: (c2030 − c2025)/5
  CHECK(igrf.models[25].g[CoefficientSet::index(1, 0)] == Approx(-29350.0).margin(1.0));
  CHECK(igrf.rate.g[CoefficientSet::index(1, 0)] == Approx(12.6).margin(0.5));
  CHECK(igrf.id == "IGRF14-A");
  o.name = "wmm2025";
  const ConvertedModel wmm = read_model_source((data_dir() / "raw" / "WMM2025.COF").string(), o);
  REQUIRE(wmm.models.size() == 1);
  CHECK(wmm.models[0].degree == 12);
  CHECK(wmm.models[0].g[CoefficientSet::index(1, 0)] == -29351.8);
  CHECK(wmm.models[0].h[CoefficientSet::index(1, 1)] == 4545.4);
  CHECK(wmm.rate.g[CoefficientSet::index(1, 0)] == 12.0);
  CHECK(wmm.rate.h[CoefficientSet::index(1, 1)] == -21.5);
  CHECK(wmm.release_date == "2024-11-13");
  // the .cof size: 8 + for each set 8 + 8·((N+1)(N+2)/2 + N(N+1)/2)
  const std::string bytes = cof_bytes(wmm);
  CHECK(bytes.size() == 8 + 2 * (8 + 8 * (91 + 78)));
  CHECK(bytes.substr(0, 8) == "WMM2025A");
}

TEST_CASE("model_id_from_name pads to 8 characters", "[model_convert]") {
  CHECK(model_id_from_name("wmm2025") == "WMM2025A");
  CHECK(model_id_from_name("igrf14") == "IGRF14-A");
  CHECK(model_id_from_name("x") == "X------A");
  CHECK(model_id_from_name("verylongname") == "VERYLONG");
}

TEST_CASE("Malformed coefficient files are rejected with file:line:column", "[model_convert]") {
  const std::string head = "    2025.0            WMM-2025        11/13/2024\n";
  const std::string ok1 = "  1  0  -29351.8       0.0       12.0        0.0\n";
  const std::string ok2 = "  1  1   -1410.8    4545.4        9.7      -21.5\n";
  const std::string end = "999999999999999999999999999999999999999999999999\n";
  CHECK(convert_error(head + ok1 + ok2 + end, "good.COF") == "(no error)");
  CHECK(convert_error(head + ok1 + "  1  1   -1410.8    45x5.4        9.7      -21.5\n" + end, "a.COF") ==
        ":3:21: expected h (nT) (a number), got '45x5.4'");
  CHECK(convert_error(head + ok1 + ok2, "b.COF") == ":3: truncated file: no end marker line of 9s");
  CHECK(convert_error(head + ok1 + "  1  1   -1410.8    4545.4        9.7\n" + end, "c.COF") ==
        ":3:1: expected 6 fields 'n m g h gdot hdot', got 5");
  CHECK(convert_error(head + ok1 + "  1  2   -1410.8    4545.4        9.7      -21.5\n" + end, "d.COF") ==
        ":3:6: order m must be 0..n, got 2");
  CHECK(convert_error(head + ok1 + end, "e.COF") == ": coefficient n=1 m=1 missing (degree 1 needs all)");
  CHECK(convert_error(head + ok1 + ok1 + ok2 + end, "f.COF") == ": coefficient n=1 m=0 given twice");
  CHECK(convert_error("2025.0 WMM-2025 13/13/2024\n" + ok1 + ok2 + end, "g.COF") ==
        ":1:17: expected the release date as MM/DD/YYYY, got '13/13/2024'");

  const std::string shc_head = "# test\n1 1 3 2 1 2000.0 2010.0\n 2000.0 2005.0 2010.0\n";
  const std::string r1 = " 1 0 -29619.4 -29554.63 -29496.57\n", r2 = " 1 1 -1728.2 -1669.05 -1586.42\n",
                    r3 = " 1 -1 5186.1 5077.99 4944.26\n";
  CHECK(convert_error(shc_head + r1 + r2 + r3, "good.shc") == "(no error)");
  CHECK(convert_error(shc_head + r1 + r2, "a.shc") ==
        ":5: truncated file: expected 3 coefficient rows for degree 1, got 2");
  CHECK(convert_error(shc_head + r1 + " 1 1 -1728.2 -1669.05\n" + r3, "b.shc") ==
        ":5:1: expected 5 fields 'n m v_1 .. v_3', got 4");
  CHECK(convert_error(shc_head + r1 + r2 + " 1 -2 5186.1 5077.99 4944.26\n", "c.shc") ==
        ":6:4: order m must be -n..n, got -2");
  CHECK(convert_error("# x\n1 1 3 2 1 2000.0 2010.0\n 2000.0 2005.0\n" + r1, "d.shc") ==
        ":3:1: expected 3 time columns, got 2");
  CHECK(convert_error("# only comments\n", "e.shc") ==
        ":1: truncated file: no parameter line 'nmin nmax ntimes order nsteps tstart tend'");
}

TEST_CASE("A failed conversion leaves no output behind", "[model_convert]") {
  const fs::path dir = magcal::test::tmp_dir() / "convert-fail";
  fs::remove_all(dir);
  fs::create_directories(dir);
  ConvertOptions o;
  o.name = "m";
  ConvertedModel m = read_model_source((data_dir() / "raw" / "WMM2025.COF").string(), o);
  // The destination directory does not exist: nothing may be created anywhere.
  CHECK_THROWS_AS(write_geographiclib_model(m, (dir / "missing" / "m.wmm").string()), CliError);
  CHECK(fs::is_empty(dir));
}
