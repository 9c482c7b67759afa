// The floor families' shading (see shading.hpp): per-pixel patterns, grout depth variation, doors.
#include <cmath>

#include "tileloc/sim/shading.hpp"

namespace tileloc::sim_shading {

namespace {

// Veins: thin bands along the level sets of a warped noise field, cut at the tile edges (each
// tile is its own slab), box-filtered over the footprint.
float marble(const SimFloor& fl, double x, double y, std::int64_t ti, std::int64_t tj, float fp) {
  const double s = fl.marble_scale;
  const double ox = 17.31 * static_cast<double>(ti), oy = 11.77 * static_cast<double>(tj);
  const double u = (x / s) + ox, v = (y / s) + oy;
  const float n = value_noise(u, v, fl.seed ^ 0x3A4Bu) + 0.5f * value_noise(2.1 * u, 2.1 * v, fl.seed ^ 0x3A4Cu);
  const float t = 2.5f * n;
  const float d = std::abs(t - static_cast<float>(std::nearbyint(t)));
  // Distance in metres: the field changes by about 2.5 * 1.5 per lattice unit s.
  const float dm = d * static_cast<float>(s) / 3.75f;
  const float hw = 0.0015f + 0.002f * (0.5f + 0.5f * value_noise(u * 0.5, v * 0.5, fl.seed ^ 0x3A4Du));
  const float cov = box_cov(dm, hw, 0.5f * fp);
  const float cloud = 0.3f * value_noise(0.5 * u, 0.5 * v, fl.seed ^ 0x3A4Eu);
  return static_cast<float>(fl.marble_amplitude) * (-cov + cloud);
}

// Wood grain along the tile's long side, its phase and colour per tile.
float planks(const SimFloor& fl, const TileGrid& g, double x, double y, std::int64_t ti, std::int64_t tj, float fp) {
  const bool along_x = g.period_x >= g.period_y;
  const double t = along_x ? x : y, n = along_x ? y : x;
  const std::uint64_t ts = key2(ti, tj, fl.seed ^ 0x9A4Bu);
  const float a = std::min(1.0f, 0.003f / std::max(fp, 1e-6f));
  const float grain = std::sin(static_cast<float>(2 * kPi * n / 0.006) + 6.28f * u01(ts) +
                               3.0f * value_noise(t / 0.3, n / 0.02, ts));
  const float fig = value_noise(t / 0.12, n / 0.03, ts ^ 0x77u);
  return static_cast<float>(fl.plank_grain) * (a * grain + 0.6f * fig);
}

// Mirror images of the ceiling fixtures: the floor point p reflects the ceiling point on the line
// from the camera's mirror image through p, at (p - C) (h + H) / h from the camera's foot C.
float gloss(const SimFloor& fl, const FloorView& view, double x, double y, float fp) {
  const double k = (view.cam_h + fl.ceiling_height) / view.cam_h;
  const double lx = view.cam_x + (x - view.cam_x) * k, ly = view.cam_y + (y - view.cam_y) * k;
  const double sx = fl.light_spacing_x, sy = fl.light_spacing_y;
  const double qx = lx - sx * ffloor(lx / sx + 0.5), qy = ly - sy * ffloor(ly / sy + 0.5);
  const float d = static_cast<float>(std::max(std::abs(qx) - 0.5 * fl.light_size_x, std::abs(qy) - 0.5 * fl.light_size_y));
  const float blur = static_cast<float>(fl.gloss_blur + fp * k);
  const float core = clamp01(0.5f - d / blur);
  const float halo = clamp01(1.0f - std::max(d, 0.0f) / 0.6f);
  return static_cast<float>(fl.gloss) * (core + 0.12f * halo * halo);
}

}  // namespace

FloorPixel floor_pattern(const SimFloor& fl, const TileGrid& g, const FloorView& view, double x, double y, float fp) {
  FloorPixel px;
  const auto ti = static_cast<std::int64_t>(ffloor((x - g.origin_x) / g.period_x));
  const auto tj = static_cast<std::int64_t>(ffloor((y - g.origin_y) / g.period_y));
  if (fl.marble_amplitude != 0) px.add += marble(fl, x, y, ti, tj, fp);
  if (fl.plank_grain != 0) px.add += planks(fl, g, x, y, ti, tj, fp);
  if (fl.wear_amplitude != 0) {
    const float n = value_noise(x / fl.wear_scale, y / fl.wear_scale, fl.seed ^ 0x3EA4u) +
                    0.3f * value_noise(4 * x / fl.wear_scale, 4 * y / fl.wear_scale, fl.seed ^ 0x3EA5u);
    const float w = clamp01((n - 0.15f) * 2.5f);
    px.add += static_cast<float>(fl.wear_amplitude) * w;
    px.grout_gain = 1 - 0.8f * w;
  }
  if (fl.gloss != 0) px.add += gloss(fl, view, x, y, fp);
  return px;
}

void grout_depth(const SimFloor& fl, std::int64_t fi, std::int64_t fj, bool lower_x, bool lower_y, float& ax,
                 float& ay) {
  // The x distance is to a line x = const (index li) whose segment runs along y within tile row fj.
  const std::int64_t li = lower_x ? fi : fi + 1, lj = lower_y ? fj : fj + 1;
  auto depth = [&](std::int64_t line, std::int64_t seg, std::uint64_t axis) {
    const std::uint64_t hs = key2(line, seg, fl.seed ^ (0x6A70u + axis));
    if (u01(sim_hash(hs)) < fl.grout_gap) return 0.0f;
    const float dl = static_cast<float>(fl.grout_line_variation) * u01(key2(line, 0, fl.seed ^ (0x6A80u + axis)));
    const float ds = static_cast<float>(fl.grout_segment_variation) * u01(hs);
    return clamp01(1 - dl - ds);
  };
  ax = depth(li, fj, 0);
  ay = depth(lj, fi, 1);
}

float wall_doors(const SimWall& w, double along, double z, float h, float r) {
  const double a = along - w.door_offset;
  const double local = a - w.door_spacing * ffloor(a / w.door_spacing + 0.5);
  const float hw = static_cast<float>(0.5 * w.door_width), fw = static_cast<float>(w.frame_width);
  const float l = static_cast<float>(local), zf = static_cast<float>(z), dh = static_cast<float>(w.door_height);
  const float outer = interval_cov(l, -hw - fw, hw + fw, h) * interval_cov(zf, -1.0f, dh + fw, h);
  if (outer <= 0) return r;
  const float door = interval_cov(l, -hw, hw, h) * interval_cov(zf, -1.0f, dh, h);
  return r * (1 - outer) + static_cast<float>(w.frame_brightness) * (outer - door) +
         static_cast<float>(w.door_brightness) * door;
}

}  // namespace tileloc::sim_shading
