#include <doctest/doctest.h>

#include <cmath>
#include <sstream>

#include "tileloc/core/errors.hpp"
#include "tileloc/io/odometry.hpp"

using namespace tileloc;

TEST_CASE("odometry: parse, record round trip") {
  const Where w{"odom.jsonl", 4};
  const auto s = parse_odometry(Json::parse(R"({"version":1,"t":1.5,"x":2,"y":-1,"theta":0.25})"), w);
  CHECK(s.t == 1.5);
  CHECK(s.pose.x == 2);
  CHECK(s.pose.y == -1);
  CHECK(s.pose.theta == 0.25);
  CHECK(odometry_record(s).dump() == R"({"version":1,"t":1.5,"x":2.0,"y":-1.0,"theta":0.25})");
  CHECK_THROWS_WITH_AS(parse_odometry(Json::parse(R"({"t":1,"x":0,"y":0})"), w),
                       doctest::Contains("odom.jsonl:4: theta"), InputError);
  CHECK_THROWS_WITH_AS(parse_odometry(Json::parse(R"({"t":"a","x":0,"y":0,"theta":0})"), w),
                       doctest::Contains("odom.jsonl:4: t"), InputError);
}

TEST_CASE("odometry: interpolation inside, at samples, outside; heading on the short arc") {
  OdometryTrack tr;
  tr.push({0.0, {0, 0, 0}});
  tr.push({1.0, {1, 2, 0.5}});
  tr.push({2.0, {1, 4, kPi - 0.1}});
  tr.push({3.0, {1, 6, -kPi + 0.1}});  // crosses +-pi
  CHECK(tr.interpolate(-0.01) == std::nullopt);
  CHECK(tr.interpolate(3.01) == std::nullopt);
  auto p = *tr.interpolate(0.25);
  CHECK(p.x == doctest::Approx(0.25));
  CHECK(p.y == doctest::Approx(0.5));
  CHECK(p.theta == doctest::Approx(0.125));
  p = *tr.interpolate(1.0);
  CHECK(p.x == 1);
  CHECK(p.theta == 0.5);
  p = *tr.interpolate(3.0);
  CHECK(p.theta == doctest::Approx(-kPi + 0.1));
  p = *tr.interpolate(2.75);  // 3/4 of the way from pi-0.1 to -pi+0.1 across pi
  CHECK(std::abs(angle_diff(p.theta, kPi - 0.1 + 0.15)) < 1e-12);
  p = *tr.interpolate(2.5);
  CHECK(std::abs(angle_diff(p.theta, kPi)) < 1e-12);
  CHECK(tr.interpolate_clamped(-5).y == 0);
  CHECK(tr.interpolate_clamped(5).y == 6);
  CHECK(tr.index_at(-1) == -1);
  CHECK(tr.index_at(0) == 0);
  CHECK(tr.index_at(1.5) == 1);
  CHECK(tr.index_at(9) == 3);
  tr.trim_before(1.5);
  CHECK(tr.size() == 3);
  CHECK(tr.t_begin() == 1.0);
  CHECK(tr.interpolate(1.5).has_value());
}

TEST_CASE("odometry: out-of-order and duplicate times are errors with the position") {
  OdometryTrack tr;
  tr.push({1.0, {}}, {"o.jsonl", 1});
  CHECK_THROWS_WITH_AS(tr.push({0.5, {}}, {"o.jsonl", 2}), doctest::Contains("o.jsonl:2: t: odometry out of order"),
                       InputError);
  CHECK_THROWS_WITH_AS(tr.push({1.0, {}}, {"o.jsonl", 3}), doctest::Contains("o.jsonl:3: t: duplicate odometry time"),
                       InputError);
  CHECK(tr.size() == 1);
}

#include <filesystem>
#include <fstream>

TEST_CASE("odometry: reader reports file:line and goes on") {
  const auto dir = std::filesystem::temp_directory_path() / "tileloc_test_odometry";
  std::filesystem::create_directories(dir);
  const auto path = (dir / "odom.jsonl").string();
  {
    std::ofstream f(path);
    f << R"({"version":1,"t":0,"x":0,"y":0,"theta":0})" "\n"
      << R"({"version":1,"t":0.02,"x":0.01,"y":0,"theta":0})" "\n"
      << R"({"version":1,"t":0.01,"x":0.02,"y":0,"theta":0})" "\n"
      << R"({"version":1,"t":0.04,"x":0.02})" "\n"
      << R"({"version":1,"t":0.06,"x":0.03,"y":0,"theta":0})" "\n";
  }
  OdometryReader r(path);
  OdomSample s;
  REQUIRE(r.next(s));
  REQUIRE(r.next(s));
  CHECK(s.t == 0.02);
  CHECK_THROWS_WITH_AS(r.next(s), doctest::Contains((path + ":3: t: odometry out of order").c_str()), InputError);
  CHECK_THROWS_WITH_AS(r.next(s), doctest::Contains((path + ":4: y").c_str()), InputError);
  REQUIRE(r.next(s));
  CHECK(s.t == 0.06);
  CHECK_FALSE(r.next(s));
  CHECK_THROWS_AS(read_odometry_file(path), InputError);
  const auto tr = read_odometry_file(path, true);
  CHECK(tr.size() == 3);
  std::filesystem::remove_all(dir);
}
