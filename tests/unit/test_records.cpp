#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/records.hpp"

using namespace tileloc;
namespace fs = std::filesystem;

TEST_CASE("records: round trip keeps unknown fields and their order") {
  std::istringstream in(
      "{\"frame\":1,\"t\":0.5,\"image\":\"a.pgm\",\"zz_unknown\":{\"k\":[1,2]},\"aa\":true}\n\n"
      "{\"frame\":2,\"t\":1.0,\"image\":\"/abs/b.pgm\",\"version\":1}\n");
  RecordReader r(in, "frames.jsonl", "/data/run");
  Json rec;
  REQUIRE(r.next(rec));
  rec["plan"] = {{"edges", 10}};
  std::ostringstream out;
  RecordWriter w(out);
  w.write(rec);
  CHECK(out.str() ==
        "{\"frame\":1,\"t\":0.5,\"image\":\"a.pgm\",\"zz_unknown\":{\"k\":[1,2]},\"aa\":true,\"plan\":{\"edges\":10}}\n");
  CHECK(r.resolve("a.pgm") == fs::path("/data/run/a.pgm"));
  REQUIRE(r.next(rec));
  CHECK(r.where().line == 3);
  CHECK(r.resolve(rec["image"].get<std::string>()) == fs::path("/abs/b.pgm"));
  CHECK_FALSE(r.next(rec));
  CHECK(w.count() == 1);
}

TEST_CASE("records: malformed lines name file and line, and the reader goes on") {
  std::istringstream in("{\"frame\":1}\n{\"frame\":\n[1,2]\n{\"frame\":4,\"version\":2}\n{\"frame\":5,\"version\":\"1\"}\n{\"frame\":6}\n");
  RecordReader r(in, "x.jsonl", ".");
  Json rec;
  REQUIRE(r.next(rec));
  try {
    r.next(rec);
    FAIL("expected an error");
  } catch (const InputError& e) {
    CHECK(std::string(e.what()).find("x.jsonl:2: malformed JSON") == 0);
    CHECK(e.code() == ExitCode::bad_input);
  }
  CHECK_THROWS_WITH_AS(r.next(rec), "x.jsonl:3: a record must be a JSON object", InputError);
  CHECK_THROWS_WITH_AS(r.next(rec), doctest::Contains("x.jsonl:4: version: unsupported record format version 2"), InputError);
  CHECK_THROWS_WITH_AS(r.next(rec), "x.jsonl:5: version: must be an integer", InputError);
  REQUIRE(r.next(rec));
  CHECK(rec["frame"] == 6);
}

TEST_CASE("records: typed field access") {
  const Json rec = Json::parse(R"({"frame":3,"t":1.5,"s":"x","b":true,"m":{"x":1e308,"arr":[1,2,"a"]},"f":2.0,"h":2.5})");
  const Where w{"f.jsonl", 7};
  CHECK(require_int(rec, "frame", w) == 3);
  CHECK(require_int(rec, "f", w) == 2);
  CHECK_THROWS_WITH_AS(require_int(rec, "h", w), "f.jsonl:7: h: expected an integer, got number", InputError);
  CHECK(require_number(rec, "t", w) == 1.5);
  CHECK(require_number(rec, "m.x", w) == 1e308);
  CHECK_THROWS_WITH_AS(require_number(rec, "s", w), "f.jsonl:7: s: expected a number, got string", InputError);
  CHECK_THROWS_WITH_AS(require_number(rec, "nope", w), "f.jsonl:7: nope: missing", InputError);
  CHECK_THROWS_WITH_AS(require_number(rec, "m.y", w), "f.jsonl:7: m.y: missing", InputError);
  CHECK_FALSE(optional_number(rec, "m.y", w).has_value());
  CHECK(require_string(rec, "s", w) == "x");
  CHECK(require_bool(rec, "b", w));
  CHECK_THROWS_WITH_AS(require_number_array(rec, "m.arr", w), "f.jsonl:7: m.arr[2]: expected a number, got string", InputError);
  CHECK_THROWS_AS(require_object(rec, "s", w), InputError);
}

TEST_CASE("records: overflowing and non-finite numbers are rejected") {
  std::istringstream in("{\"t\":1e999}\n{\"t\":NaN}\n");
  RecordReader r(in, "a", ".");
  Json rec;
  CHECK_THROWS_WITH_AS(r.next(rec), doctest::Contains("a:1: malformed JSON: number overflow"), InputError);
  CHECK_THROWS_WITH_AS(r.next(rec), doctest::Contains("a:2: malformed JSON"), InputError);
  Json inf = {{"t", std::numeric_limits<double>::infinity()}};
  CHECK_THROWS_WITH_AS(require_number(inf, "t", Where{"a", 1}), "a:1: t: not a finite number", InputError);
}

TEST_CASE("records: AtomicFile leaves nothing under the final name until commit") {
  const fs::path dir = fs::temp_directory_path() / "tileloc_atomic_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path p = dir / "out.jsonl";
  {
    std::ofstream(p) << "old\n";
    AtomicFile f(p);
    f.stream() << "new\n";
    // destroyed without commit: the old content survives, no temp file remains
  }
  {
    std::ifstream in(p);
    std::string s;
    std::getline(in, s);
    CHECK(s == "old");
  }
  CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 1);
  {
    AtomicFile f(p);
    f.stream() << "new\n";
    f.commit();
  }
  std::ifstream in(p);
  std::string s;
  std::getline(in, s);
  CHECK(s == "new");
  CHECK_THROWS_AS(AtomicFile(dir / "no" / "such" / "dir.txt"), IoError);
  fs::remove_all(dir);
}
