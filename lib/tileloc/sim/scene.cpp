#include "tileloc/sim/scene.hpp"

#include <cmath>

#include "tileloc/core/errors.hpp"

namespace tileloc {

CameraModel sim_default_camera() {
  CameraIntrinsics in;
  CameraMount m;
  m.roll = deg2rad(0.3);
  m.yaw = deg2rad(-0.2);
  m.pitch = deg2rad(36.15);
  return CameraModel(in, m);
}

namespace {

// Reads optional fields with type checks; errors name the file and the dotted field.
struct Getter {
  const std::string& where;
  std::string prefix;

  [[noreturn]] void bad(const std::string& key, const std::string& what) const {
    throw InputError(where, 0, prefix + key, what);
  }
  void num(const Json& o, const char* k, double& v) const {
    if (!o.contains(k)) return;
    const Json& x = o.at(k);
    if (!x.is_number()) bad(k, "expected a number");
    v = x.get<double>();
    if (!std::isfinite(v)) bad(k, "not finite");
  }
  void pos(const Json& o, const char* k, double& v) const {
    num(o, k, v);
    if (o.contains(k) && !(v > 0)) bad(k, "must be positive");
  }
  void integer(const Json& o, const char* k, int& v) const {
    if (!o.contains(k)) return;
    const Json& x = o.at(k);
    if (!x.is_number_integer()) bad(k, "expected an integer");
    v = x.get<int>();
  }
  void u64(const Json& o, const char* k, std::uint64_t& v) const {
    if (!o.contains(k)) return;
    const Json& x = o.at(k);
    if (!x.is_number_unsigned() && !(x.is_number_integer() && x.get<long long>() >= 0))
      bad(k, "expected a non-negative integer");
    v = x.get<std::uint64_t>();
  }
  void str(const Json& o, const char* k, std::string& v) const {
    if (!o.contains(k)) return;
    const Json& x = o.at(k);
    if (!x.is_string()) bad(k, "expected a string");
    v = x.get<std::string>();
  }
  const Json* obj(const Json& o, const char* k) const {
    if (!o.contains(k)) return nullptr;
    if (!o.at(k).is_object()) bad(k, "expected an object");
    return &o.at(k);
  }
  const Json* arr(const Json& o, const char* k) const {
    if (!o.contains(k)) return nullptr;
    if (!o.at(k).is_array()) bad(k, "expected an array");
    return &o.at(k);
  }
  Getter sub(const std::string& k) const { return Getter{where, prefix + k + "."}; }
};

template <class T, class F>
void read_list(const Getter& g, const Json& j, const char* key, std::vector<T>& out, F&& one) {
  const Json* a = g.arr(j, key);
  if (!a) return;
  out.clear();
  for (size_t i = 0; i < a->size(); ++i) {
    const Json& e = (*a)[i];
    const Getter gi = g.sub(std::string(key) + "[" + std::to_string(i) + "]");
    if (!e.is_object()) g.bad(std::string(key) + "[" + std::to_string(i) + "]", "expected an object");
    T t;
    one(gi, e, t);
    out.push_back(t);
  }
}

}  // namespace

Json SimScene::to_json() const {
  Json j;
  j["version"] = kRecordVersion;
  j["grid"] = {{"period_x", grid.period_x}, {"period_y", grid.period_y}, {"origin_x", grid.origin_x},
               {"origin_y", grid.origin_y}};
  const SimFloor& f = floor;
  j["floor"] = {{"tile_brightness", f.tile_brightness}, {"tile_variation", f.tile_variation},
                {"grout_width", f.grout_width}, {"grout_brightness", f.grout_brightness},
                {"speckle_amplitude", f.speckle_amplitude}, {"speckle_scale", f.speckle_scale},
                {"fleck_density", f.fleck_density}, {"fleck_cell", f.fleck_cell},
                {"fleck_radius", f.fleck_radius}, {"fleck_contrast", f.fleck_contrast}, {"seed", f.seed}};
  // The floor families' fields only when one is in use (scene files of before stay as they were).
  if (f.has_pattern() || f.grout_varies() || f.checker_contrast != 0) {
    const std::pair<const char*, double> extra[] = {
        {"grout_line_variation", f.grout_line_variation}, {"grout_segment_variation", f.grout_segment_variation},
        {"grout_gap", f.grout_gap}, {"checker_contrast", f.checker_contrast},
        {"marble_amplitude", f.marble_amplitude}, {"marble_scale", f.marble_scale},
        {"plank_grain", f.plank_grain}, {"wear_amplitude", f.wear_amplitude}, {"wear_scale", f.wear_scale},
        {"gloss", f.gloss}, {"ceiling_height", f.ceiling_height}, {"light_spacing_x", f.light_spacing_x},
        {"light_spacing_y", f.light_spacing_y}, {"light_size_x", f.light_size_x},
        {"light_size_y", f.light_size_y}, {"gloss_blur", f.gloss_blur}};
    for (const auto& [k, v] : extra) j["floor"][k] = v;
  }
  j["stains"] = Json::array();
  for (const auto& s : stains)
    j["stains"].push_back({{"x", s.x}, {"y", s.y}, {"radius", s.radius}, {"darkness", s.darkness}});
  j["streaks"] = Json::array();
  for (const auto& s : streaks)
    j["streaks"].push_back({{"cx", s.cx}, {"cy", s.cy}, {"radius", s.radius}, {"a0", s.a0}, {"a1", s.a1},
                            {"width", s.width}, {"darkness", s.darkness}});
  j["strips"] = Json::array();
  for (const auto& s : strips)
    j["strips"].push_back({{"kind", s.kind}, {"x0", s.x0}, {"y0", s.y0}, {"x1", s.x1}, {"y1", s.y1},
                           {"width", s.width}, {"brightness", s.brightness}});
  j["tarps"] = Json::array();
  for (const auto& t : tarps) {
    Json c = Json::array();
    for (const auto& p : t.corners) c.push_back(Json::array({p.x, p.y}));
    j["tarps"].push_back({{"corners", c}, {"brightness", t.brightness}, {"wrinkle", t.wrinkle}, {"seed", t.seed}});
  }
  j["marks"] = Json::array();
  for (const auto& m : marks)
    j["marks"].push_back({{"x", m.x}, {"y", m.y}, {"size", m.size}, {"brightness", m.brightness}});
  j["walls"] = Json::array();
  for (const auto& w : walls)
    j["walls"].push_back({{"x0", w.x0}, {"y0", w.y0}, {"x1", w.x1}, {"y1", w.y1}, {"height", w.height},
                          {"base_height", w.base_height}, {"base_brightness", w.base_brightness},
                          {"brightness", w.brightness}, {"texture", w.texture}, {"joint_h", w.joint_h},
                          {"joint_w", w.joint_w}});
  for (size_t i = 0; i < walls.size(); ++i) {
    const SimWall& w = walls[i];
    if (w.joint_width != SimWall{}.joint_width) j["walls"][i]["joint_width"] = w.joint_width;
    if (w.door_spacing > 0) {
      const std::pair<const char*, double> door[] = {
          {"door_spacing", w.door_spacing}, {"door_offset", w.door_offset}, {"door_width", w.door_width},
          {"door_height", w.door_height}, {"frame_width", w.frame_width}, {"door_brightness", w.door_brightness},
          {"frame_brightness", w.frame_brightness}};
      for (const auto& [k, v] : door) j["walls"][i][k] = v;
    }
  }
  j["leds"] = {{"count", leds.count}, {"x", leds.x}, {"y", leds.y}, {"spacing", leds.spacing},
               {"radius", leds.radius}, {"on_brightness", leds.on_brightness},
               {"off_brightness", leds.off_brightness}, {"period", leds.period}};
  j["background"] = background;
  j["camera"] = camera.to_json();
  const SimSensor& s = sensor;
  j["sensor"] = {{"gain", s.gain}, {"vignetting", s.vignetting}, {"shot_noise", s.shot_noise},
                 {"read_noise", s.read_noise}, {"psf_sigma", s.psf_sigma}, {"exposure_time", s.exposure_time},
                 {"blur_samples", s.blur_samples}, {"gain_r", s.gain_r}, {"gain_g", s.gain_g}, {"gain_b", s.gain_b}};
  j["supersample"] = supersample;
  return j;
}

SimScene SimScene::from_json(const Json& j, const std::string& where) {
  SimScene sc;
  const Getter g{where, ""};
  if (!j.is_object()) throw InputError(where, 0, "", "a scene must be a JSON object");
  if (j.contains("version")) {
    if (!j.at("version").is_number_integer() || j.at("version").get<long long>() != kRecordVersion)
      g.bad("version", "unsupported scene version (expected 1)");
  }
  if (const Json* o = g.obj(j, "grid")) {
    const Getter h = g.sub("grid");
    h.pos(*o, "period_x", sc.grid.period_x);
    h.pos(*o, "period_y", sc.grid.period_y);
    h.num(*o, "origin_x", sc.grid.origin_x);
    h.num(*o, "origin_y", sc.grid.origin_y);
  }
  if (const Json* o = g.obj(j, "floor")) {
    const Getter h = g.sub("floor");
    SimFloor& f = sc.floor;
    h.num(*o, "tile_brightness", f.tile_brightness);
    h.num(*o, "tile_variation", f.tile_variation);
    h.num(*o, "grout_width", f.grout_width);
    h.num(*o, "grout_brightness", f.grout_brightness);
    h.num(*o, "speckle_amplitude", f.speckle_amplitude);
    h.pos(*o, "speckle_scale", f.speckle_scale);
    h.num(*o, "fleck_density", f.fleck_density);
    h.pos(*o, "fleck_cell", f.fleck_cell);
    h.num(*o, "fleck_radius", f.fleck_radius);
    h.num(*o, "fleck_contrast", f.fleck_contrast);
    h.u64(*o, "seed", f.seed);
    h.num(*o, "grout_line_variation", f.grout_line_variation);
    h.num(*o, "grout_segment_variation", f.grout_segment_variation);
    h.num(*o, "grout_gap", f.grout_gap);
    h.num(*o, "checker_contrast", f.checker_contrast);
    h.num(*o, "marble_amplitude", f.marble_amplitude);
    h.pos(*o, "marble_scale", f.marble_scale);
    h.num(*o, "plank_grain", f.plank_grain);
    h.num(*o, "wear_amplitude", f.wear_amplitude);
    h.pos(*o, "wear_scale", f.wear_scale);
    h.num(*o, "gloss", f.gloss);
    h.pos(*o, "ceiling_height", f.ceiling_height);
    h.pos(*o, "light_spacing_x", f.light_spacing_x);
    h.pos(*o, "light_spacing_y", f.light_spacing_y);
    h.pos(*o, "light_size_x", f.light_size_x);
    h.pos(*o, "light_size_y", f.light_size_y);
    h.pos(*o, "gloss_blur", f.gloss_blur);
    if (f.grout_gap < 0 || f.grout_gap > 1) h.bad("grout_gap", "expected 0..1");
  }
  read_list(g, j, "stains", sc.stains, [](const Getter& h, const Json& e, SimStain& s) {
    h.num(e, "x", s.x); h.num(e, "y", s.y); h.pos(e, "radius", s.radius); h.num(e, "darkness", s.darkness);
  });
  read_list(g, j, "streaks", sc.streaks, [](const Getter& h, const Json& e, SimStreak& s) {
    h.num(e, "cx", s.cx); h.num(e, "cy", s.cy); h.pos(e, "radius", s.radius); h.num(e, "a0", s.a0);
    h.num(e, "a1", s.a1); h.pos(e, "width", s.width); h.num(e, "darkness", s.darkness);
  });
  read_list(g, j, "strips", sc.strips, [](const Getter& h, const Json& e, SimStrip& s) {
    h.str(e, "kind", s.kind);
    if (s.kind != "tape" && s.kind != "wood" && s.kind != "metal")
      h.bad("kind", "expected \"tape\", \"wood\" or \"metal\"");
    h.num(e, "x0", s.x0); h.num(e, "y0", s.y0); h.num(e, "x1", s.x1); h.num(e, "y1", s.y1);
    h.pos(e, "width", s.width); h.num(e, "brightness", s.brightness);
  });
  read_list(g, j, "tarps", sc.tarps, [](const Getter& h, const Json& e, SimTarp& t) {
    const Json* c = h.arr(e, "corners");
    if (!c || c->size() < 3) h.bad("corners", "expected an array of at least 3 [x, y] corners");
    for (const Json& p : *c) {
      if (!p.is_array() || p.size() != 2 || !p[0].is_number() || !p[1].is_number())
        h.bad("corners", "expected [x, y] number pairs");
      t.corners.push_back({p[0].get<double>(), p[1].get<double>()});
    }
    h.num(e, "brightness", t.brightness); h.num(e, "wrinkle", t.wrinkle); h.u64(e, "seed", t.seed);
  });
  read_list(g, j, "marks", sc.marks, [](const Getter& h, const Json& e, SimMark& m) {
    h.num(e, "x", m.x); h.num(e, "y", m.y); h.pos(e, "size", m.size); h.num(e, "brightness", m.brightness);
  });
  read_list(g, j, "walls", sc.walls, [](const Getter& h, const Json& e, SimWall& w) {
    h.num(e, "x0", w.x0); h.num(e, "y0", w.y0); h.num(e, "x1", w.x1); h.num(e, "y1", w.y1);
    h.pos(e, "height", w.height); h.num(e, "base_height", w.base_height);
    h.num(e, "base_brightness", w.base_brightness); h.num(e, "brightness", w.brightness);
    h.num(e, "texture", w.texture); h.pos(e, "joint_h", w.joint_h); h.pos(e, "joint_w", w.joint_w);
    h.pos(e, "joint_width", w.joint_width); h.num(e, "door_spacing", w.door_spacing);
    h.num(e, "door_offset", w.door_offset); h.pos(e, "door_width", w.door_width);
    h.pos(e, "door_height", w.door_height); h.pos(e, "frame_width", w.frame_width);
    h.num(e, "door_brightness", w.door_brightness); h.num(e, "frame_brightness", w.frame_brightness);
    if (std::hypot(w.x1 - w.x0, w.y1 - w.y0) < 1e-6) h.bad("x1", "wall has zero length");
  });
  if (const Json* o = g.obj(j, "leds")) {
    const Getter h = g.sub("leds");
    SimLeds& l = sc.leds;
    h.integer(*o, "count", l.count);
    if (l.count < 0 || l.count > 48) h.bad("count", "expected 0..48");
    h.num(*o, "x", l.x); h.num(*o, "y", l.y); h.num(*o, "spacing", l.spacing); h.pos(*o, "radius", l.radius);
    h.num(*o, "on_brightness", l.on_brightness); h.num(*o, "off_brightness", l.off_brightness);
    h.pos(*o, "period", l.period);
  }
  g.num(j, "background", sc.background);
  if (const Json* o = g.obj(j, "camera")) {
    try {
      sc.camera = CameraModel::from_json(*o);
    } catch (const nlohmann::json::exception& e) {
      g.bad("camera", std::string("bad camera: ") + e.what());
    }
    if (sc.camera.intrinsics().width <= 0 || sc.camera.intrinsics().height <= 0)
      g.bad("camera.width", "image size must be positive");
  }
  if (const Json* o = g.obj(j, "sensor")) {
    const Getter h = g.sub("sensor");
    SimSensor& s = sc.sensor;
    h.num(*o, "gain", s.gain); h.num(*o, "vignetting", s.vignetting); h.num(*o, "shot_noise", s.shot_noise);
    h.num(*o, "read_noise", s.read_noise); h.num(*o, "psf_sigma", s.psf_sigma);
    h.num(*o, "exposure_time", s.exposure_time); h.integer(*o, "blur_samples", s.blur_samples);
    h.num(*o, "gain_r", s.gain_r); h.num(*o, "gain_g", s.gain_g); h.num(*o, "gain_b", s.gain_b);
    if (s.shot_noise < 0 || s.read_noise < 0 || s.exposure_time < 0 || s.blur_samples < 0 || s.psf_sigma < 0)
      h.bad("", "noise, exposure, blur and psf parameters must be non-negative");
  }
  g.integer(j, "supersample", sc.supersample);
  if (sc.supersample < 1 || sc.supersample > 8) g.bad("supersample", "expected 1..8");
  return sc;
}

SimScene SimScene::load(const std::string& path) { return from_json(read_json_file(path), path); }

std::vector<std::string> SimScene::clutter() const {
  std::vector<std::string> c;
  if (!stains.empty()) c.push_back("stains");
  if (!streaks.empty()) c.push_back("streaks");
  bool tape = false, wood = false, metal = false;
  for (const auto& s : strips) (s.kind == "wood" ? wood : (s.kind == "metal" ? metal : tape)) = true;
  if (tape) c.push_back("tape");
  if (wood) c.push_back("wood");
  if (metal) c.push_back("metal");
  if (!tarps.empty()) c.push_back("tarp");
  if (!walls.empty()) c.push_back("walls");
  if (!marks.empty()) c.push_back("marks");
  if (leds.count > 0) c.push_back("leds");
  return c;
}

}  // namespace tileloc
