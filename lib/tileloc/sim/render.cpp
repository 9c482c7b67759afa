#include "tileloc/sim/render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include <opencv2/imgproc.hpp>

#include "tileloc/sim/shading.hpp"

namespace tileloc {

using namespace sim_shading;

namespace {

constexpr double kClutterRange = 15.0;  // m: floor farther than this shows only tiles
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();

struct Box {
  double x0, y0, x1, y1;
  bool overlaps(const Box& o) const { return x0 <= o.x1 && o.x0 <= x1 && y0 <= o.y1 && o.y0 <= y1; }
};

struct StripP {
  const SimStrip* s;
  bool wood, metal;
  double ux, uy, len, hw;
  Box box;
};
struct TarpP {
  const SimTarp* t;
  std::vector<Vec2> p;
  std::vector<Vec2> n;  // outward unit normals
  std::vector<double> c;  // n . p_i
  Box box;
  double dir[3][2], freq[3], phase[3];
};
struct WallR {  // a wall in the robot frame of one exposure pose
  const SimWall* w;
  double ax, ay, ex, ey, len;
  float axf, ayf, exf, eyf, hf;  // foot start relative to the camera, direction, height
  float cam_side;                 // sign of cross(e, camera - a)
};

// Everything of a scene that a frame needs, culled to the frame's view and binned on a coarse
// grid so that a floor point only visits the clutter near it.
enum ItemKind : std::uint32_t { kStain = 0, kStreak, kStrip, kTarp, kMark, kLed };
struct StreakP {
  const SimStreak* s;
  Box box;
};
struct FrameScene {
  const SimScene* sc;
  bool grout_varies = false, checker = false;  // the floor families' per-sample terms, once per frame
  std::vector<const SimStain*> stains;
  std::vector<StreakP> streaks;
  std::vector<StripP> strips;
  std::vector<TarpP> tarps;
  std::vector<const SimMark*> marks;
  std::vector<Vec2> leds;
  std::vector<float> led_level;
  // Bins: items (kind << 24 | index) in drawing order.
  double bx0 = 0, by0 = 0, bcell = 0.5;
  int bnx = 0, bny = 0;
  std::vector<std::vector<std::uint32_t>> bins;
  mutable double* hits = nullptr;  // per ItemKind (+ walls at kLed + 1, wood at + 2, metal + 3): samples covered

  void bin(std::uint32_t code, const Box& b) {
    const int i0 = std::max(0, static_cast<int>(std::floor((b.x0 - bx0) / bcell)));
    const int j0 = std::max(0, static_cast<int>(std::floor((b.y0 - by0) / bcell)));
    const int i1 = std::min(bnx - 1, static_cast<int>(std::floor((b.x1 - bx0) / bcell)));
    const int j1 = std::min(bny - 1, static_cast<int>(std::floor((b.y1 - by0) / bcell)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) bins[static_cast<size_t>(j) * bnx + i].push_back(code);
  }
  const std::vector<std::uint32_t>* items_at(double x, double y) const {
    const int i = static_cast<int>(ffloor((x - bx0) / bcell)), j = static_cast<int>(ffloor((y - by0) / bcell));
    if (i < 0 || j < 0 || i >= bnx || j >= bny) return nullptr;
    const auto& v = bins[static_cast<size_t>(j) * bnx + i];
    return v.empty() ? nullptr : &v;
  }
};

// The fine texture of the floor (speckle and chips), evaluated once per pixel with the pixel's
// footprint (fp = its width in metres): an additive reflectance offset.
float floor_texture(const SimFloor& fl, double x, double y, float fp) {
  float r = 0;
  if (fl.speckle_amplitude != 0) {
    const float a = std::min(1.0f, static_cast<float>(fl.speckle_scale) / fp);
    if (a > 0.02f)
      r += static_cast<float>(fl.speckle_amplitude) * a *
           value_noise(x / fl.speckle_scale, y / fl.speckle_scale, fl.seed ^ 0xA5A5u);
  }
  if (fl.fleck_density > 0 && fl.fleck_contrast != 0) {
    const double C = fl.fleck_cell;
    const double ci = ffloor(x / C), cj = ffloor(y / C);
    const std::uint64_t h = key2(static_cast<std::int64_t>(ci), static_cast<std::int64_t>(cj), fl.seed ^ 0xF1ECu);
    if (u01(h) < fl.fleck_density) {
      const std::uint64_t h2 = sim_hash(h);
      const double px = (ci + 0.3 + 0.4 * u01(h2)) * C, py = (cj + 0.3 + 0.4 * u01(h2 << 24)) * C;
      const float rad = static_cast<float>(fl.fleck_radius) * (0.35f + 0.65f * u01(sim_hash(h2)));
      const float d = static_cast<float>(std::sqrt((x - px) * (x - px) + (y - py) * (y - py)));
      const float cov = clamp01(0.5f + (rad - d) / fp) * std::min(1.0f, 2 * rad / fp);
      if (cov > 0) {
        const float sgn = (h2 & 7) < 5 ? -1.0f : 1.0f;
        r += sgn * static_cast<float>(fl.fleck_contrast) * cov;
      }
    }
  }
  return r;
}

float shade_floor(const FrameScene& fs, double x, double y, float hx, float hy, bool near, float texture,
                  float grout_gain) {
  const SimScene& sc = *fs.sc;
  const SimFloor& fl = sc.floor;
  const TileGrid& g = sc.grid;
  // Tiles and grout.
  const double gx = (x - g.origin_x) / g.period_x, gy = (y - g.origin_y) / g.period_y;
  const double fi = ffloor(gx), fj = ffloor(gy);
  const float rx = static_cast<float>((gx - fi) * g.period_x), ry = static_cast<float>((gy - fj) * g.period_y);
  const float dx = std::min(rx, static_cast<float>(g.period_x) - rx);
  const float dy = std::min(ry, static_cast<float>(g.period_y) - ry);
  const float hw = static_cast<float>(0.5 * fl.grout_width);
  float cx = box_cov(dx, hw, hx), cy = box_cov(dy, hw, hy);
  const auto ti = static_cast<std::int64_t>(fi), tj = static_cast<std::int64_t>(fj);
  if (fs.grout_varies && (cx > 0 || cy > 0)) {
    float ax, ay;
    grout_depth(fl, ti, tj, rx <= dx, ry <= dy, ax, ay);
    cx *= ax;
    cy *= ay;
  }
  const float cg = (cx + cy - cx * cy) * grout_gain;
  const float tv = u01(key2(ti, tj, fl.seed ^ 0x51u));
  float r = static_cast<float>(fl.tile_brightness * (1 + fl.tile_variation * (2 * tv - 1))) + texture;
  if (fs.checker && ((ti + tj) & 1)) r *= static_cast<float>(1 - fl.checker_contrast);
  r += (static_cast<float>(fl.grout_brightness) + 0.5f * texture - r) * cg;
  if (!near) return r;
  const std::vector<std::uint32_t>* items = fs.items_at(x, y);
  if (!items) return r;
  const float fp = 2 * std::max(hx, hy);

  for (const std::uint32_t code : *items) {
    const std::uint32_t idx = code & 0xFFFFFFu;
    switch (code >> 24) {
      case kStain: {
        const SimStain* s = fs.stains[idx];
        const double ddx = x - s->x, ddy = y - s->y;
        const double d2 = ddx * ddx + ddy * ddy;
        if (d2 > s->radius * s->radius) break;
        const float q = static_cast<float>(std::sqrt(d2) / s->radius);
        const float blot = 0.6f + 0.4f * value_noise(x / 0.03, y / 0.03, 0x57A1u);
        const float edge = 1 - q * q;
        r *= 1 - static_cast<float>(s->darkness) * clamp01(edge * 2.0f) * blot;
        fs.hits[kStain] += 1;
        break;
      }
      case kStreak: {
        const StreakP& sp = fs.streaks[idx];
        if (x < sp.box.x0 || x > sp.box.x1 || y < sp.box.y0 || y > sp.box.y1) break;
        const SimStreak* s = sp.s;
        const double ddx = x - s->cx, ddy = y - s->cy;
        const float d = static_cast<float>(std::sqrt(ddx * ddx + ddy * ddy) - s->radius);
        const float h = 0.5f * (hx + hy);
        if (std::abs(d) > 0.5f * static_cast<float>(s->width) + h) break;
        const double span = s->a1 - s->a0;
        const double ang = wrap_angle(std::atan2(ddy, ddx) - s->a0);
        const double frac = (ang < 0 ? ang + 2 * kPi : ang) / span;
        if (frac < 0 || frac > 1) break;
        const float taper = static_cast<float>(std::sin(kPi * frac));
        const float cov = box_cov(d, 0.5f * static_cast<float>(s->width), h);
        r *= 1 - static_cast<float>(s->darkness) * std::sqrt(taper) * cov;
        fs.hits[kStreak] += cov;
        break;
      }
      case kStrip: {
        const StripP& s = fs.strips[idx];
        const double px = x - s.s->x0, py = y - s.s->y0;
        const double t = px * s.ux + py * s.uy, n = -px * s.uy + py * s.ux;
        const float hn = std::abs(static_cast<float>(s.uy)) * hx + std::abs(static_cast<float>(s.ux)) * hy;
        const float ht = std::abs(static_cast<float>(s.ux)) * hx + std::abs(static_cast<float>(s.uy)) * hy;
        const float cov = box_cov(static_cast<float>(n), static_cast<float>(s.hw), hn) *
                          interval_cov(static_cast<float>(t), 0.0f, static_cast<float>(s.len), ht);
        if (cov <= 0) break;
        float b = static_cast<float>(s.s->brightness);
        if (s.wood) {
          const float a = std::min(1.0f, 0.004f / std::max(hn, 1e-6f));
          const float grain = std::sin(static_cast<float>(2 * kPi * n / 0.0045) +
                                       2.5f * value_noise(t / 0.15, n / 0.01, 0xB00Du));
          b *= 1 + 0.12f * a * grain + 0.05f * value_noise(t / 0.05, n / 0.02, 0xB00Eu);
        } else if (s.metal) {
          // Brushed along its length, with a bright bevel 2 mm wide at each edge.
          const float edge = box_cov(static_cast<float>(s.hw - std::abs(n)), 0.002f, hn);
          b *= 1 + 0.06f * value_noise(t / 0.2, n / 0.0015, 0x3E7Au) + 0.3f * edge;
        }
        r += (b - r) * cov;
        fs.hits[s.wood ? kLed + 2 : (s.metal ? kLed + 3 : kStrip)] += cov;
        break;
      }
      case kTarp: {
        const TarpP& tp = fs.tarps[idx];
        if (x < tp.box.x0 - fp || x > tp.box.x1 + fp || y < tp.box.y0 - fp || y > tp.box.y1 + fp) break;
        double sd = -1e9;
        for (size_t i = 0; i < tp.p.size(); ++i) sd = std::max(sd, tp.n[i].x * x + tp.n[i].y * y - tp.c[i]);
        const float cov = clamp01(0.5f - static_cast<float>(sd) / fp);
        if (cov <= 0) break;
        double w = 0;
        for (int k = 0; k < 3; ++k) w += std::sin((tp.dir[k][0] * x + tp.dir[k][1] * y) * tp.freq[k] + tp.phase[k]);
        const float b = static_cast<float>(tp.t->brightness * (1 + tp.t->wrinkle * w / 1.5));
        r += (b - r) * cov;
        fs.hits[kTarp] += cov;
        break;
      }
      case kMark: {
        const SimMark* m = fs.marks[idx];
        const float h = static_cast<float>(0.5 * m->size);
        const float c = box_cov(static_cast<float>(x - m->x), h, hx) * box_cov(static_cast<float>(y - m->y), h, hy);
        if (c > 0) {
          r += (static_cast<float>(m->brightness) - r) * c;
          fs.hits[kMark] += c;
        }
        break;
      }
      case kLed: {
        const float rad = static_cast<float>(sc.leds.radius);
        const Vec2& p = fs.leds[idx];
        const float d = static_cast<float>(std::sqrt((x - p.x) * (x - p.x) + (y - p.y) * (y - p.y)));
        if (d > rad + fp) break;
        const float cov = clamp01(0.5f + (rad - d) / fp);
        r += (fs.led_level[idx] - r) * cov;
        fs.hits[kLed] += cov;
        break;
      }
      default:
        break;
    }
  }
  return r;
}

float shade_wall_plain(const SimWall& w, double along, double z, float foot) {
  if (z < w.base_height) {
    const float n = value_noise(along / 0.05, z / 0.05, 0xBA5Eu);
    return static_cast<float>(w.base_brightness) * (1 + 0.15f * n);
  }
  const double zz = z - w.base_height;
  const double course = ffloor(zz / w.joint_h);
  const double shift = (static_cast<std::int64_t>(course) & 1) ? 0.5 * w.joint_w : 0.0;
  const double aa = along + shift;
  const double block = ffloor(aa / w.joint_w);
  const float dz = static_cast<float>(std::min(zz - course * w.joint_h, (course + 1) * w.joint_h - zz));
  const float da = static_cast<float>(std::min(aa - block * w.joint_w, (block + 1) * w.joint_w - aa));
  const float jw = static_cast<float>(w.joint_width), h = std::max(foot * 0.5f, 1e-4f);
  const float cj = std::max(box_cov(dz, jw, h), box_cov(da, jw, h));
  const float tb = u01(key2(static_cast<std::int64_t>(block), static_cast<std::int64_t>(course), 0xB10Cu));
  const float tex = static_cast<float>(w.texture);
  float r = static_cast<float>(w.brightness) * (1 + 0.4f * tex * (2 * tb - 1));
  const float a = std::min(1.0f, 0.01f / foot);
  r *= 1 + 0.3f * tex * a * value_noise(along / 0.01, z / 0.01, 0x7E47u);
  return r * (1 - tex * 1.6f * cj);
}

float shade_wall(const SimWall& w, double along, double z, float foot) {
  const float r = shade_wall_plain(w, along, z, foot);
  return w.door_spacing > 0 ? wall_doors(w, along, z, std::max(foot * 0.5f, 1e-4f), r) : r;
}

}  // namespace

cv::Matx33d SimRenderer::camera_rotation(const CameraMount& m) {
  // Same convention as CameraModel (camera.cpp): R = Rz(yaw) * Ry(pitch) * R0 * Rroll.
  const cv::Matx33d R0(0, 0, 1, -1, 0, 0, 0, -1, 0);
  const double cy = std::cos(m.yaw), sy = std::sin(m.yaw);
  const double cp = std::cos(m.pitch), sp = std::sin(m.pitch);
  const double cr = std::cos(m.roll), sr = std::sin(m.roll);
  const cv::Matx33d Rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  const cv::Matx33d Ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp);
  const cv::Matx33d Rroll(cr, -sr, 0, sr, cr, 0, 0, 0, 1);
  return Rz * Ry * R0 * Rroll;
}

cv::Vec3d SimRenderer::ray(cv::Point2d uv, cv::Point2d& warm) const {
  const CameraIntrinsics& in = cam_.intrinsics();
  const cv::Point2d xd((uv.x - in.cx) / in.fx, (uv.y - in.cy) / in.fy);
  cv::Point2d x = warm;
  for (int it = 0; it < 30; ++it) {
    const double r2 = x.x * x.x + x.y * x.y;
    const double rad = 1 + in.k1 * r2 + in.k2 * r2 * r2 + in.k3 * r2 * r2 * r2;
    const double drad = in.k1 + 2 * in.k2 * r2 + 3 * in.k3 * r2 * r2;  // d rad / d r2
    const double fx = x.x * rad + 2 * in.p1 * x.x * x.y + in.p2 * (r2 + 2 * x.x * x.x) - xd.x;
    const double fy = x.y * rad + in.p1 * (r2 + 2 * x.y * x.y) + 2 * in.p2 * x.x * x.y - xd.y;
    if (fx * fx + fy * fy < 1e-26) break;
    const double a = rad + 2 * x.x * x.x * drad + 2 * in.p1 * x.y + 6 * in.p2 * x.x;
    const double b = 2 * x.x * x.y * drad + 2 * in.p1 * x.x + 2 * in.p2 * x.y;
    const double c = 2 * x.x * x.y * drad + 2 * in.p1 * x.x + 2 * in.p2 * x.y;
    const double d = rad + 2 * x.y * x.y * drad + 6 * in.p1 * x.y + 2 * in.p2 * x.x;
    const double det = a * d - b * c;
    if (std::abs(det) < 1e-12) break;
    x.x -= (d * fx - b * fy) / det;
    x.y -= (-c * fx + a * fy) / det;
  }
  warm = x;
  cv::Vec3d dir = R_ * cv::Vec3d(x.x, x.y, 1.0);
  return dir / cv::norm(dir);
}

SimRenderer::SimRenderer(const CameraModel& cam, int supersample)
    : cam_(cam), R_(camera_rotation(cam.mount())), ss_(std::clamp(supersample, 1, 8)),
      w_(cam.intrinsics().width), h_(cam.intrinsics().height) {
  const int S = ss_ * ss_;
  const size_t n = static_cast<size_t>(w_) * h_ * S;
  dir_.resize(3 * n);
  floor_.resize(2 * n);
  sfloor_.resize(n);
  jac_.resize(4 * static_cast<size_t>(w_) * h_);
  vignette_.resize(static_cast<size_t>(w_) * h_);
  const cv::Vec3d o = cam_.origin();
  const CameraIntrinsics& in = cam_.intrinsics();
  double bb[4] = {1e9, 1e9, -1e9, -1e9};
  auto floor_hit = [&](const cv::Vec3d& d, double& s, double& fx, double& fy) {
    if (d[2] >= -1e-9) return false;
    s = -o[2] / d[2];
    fx = o[0] + s * d[0];
    fy = o[1] + s * d[1];
    return true;
  };
  // Samples.
  cv::Point2d warm_row(0, 0);
  for (int v = 0; v < h_; ++v) {
    for (int sy = 0; sy < ss_; ++sy) {
      const double vv = v - 0.5 + (sy + 0.5) / ss_;
      cv::Point2d warm = warm_row;
      for (int u = 0; u < w_; ++u) {
        for (int sx = 0; sx < ss_; ++sx) {
          const double uu = u - 0.5 + (sx + 0.5) / ss_;
          const cv::Vec3d d = ray({uu, vv}, warm);
          if (u == 0 && sx == 0) warm_row = warm;
          const size_t i = (static_cast<size_t>(v) * w_ + u) * S + sy * ss_ + sx;
          dir_[3 * i] = static_cast<float>(d[0]);
          dir_[3 * i + 1] = static_cast<float>(d[1]);
          dir_[3 * i + 2] = static_cast<float>(d[2]);
          double s, fx, fy;
          if (floor_hit(d, s, fx, fy)) {
            floor_[2 * i] = static_cast<float>(fx);
            floor_[2 * i + 1] = static_cast<float>(fy);
            sfloor_[i] = static_cast<float>(s);
            if (s < kClutterRange) {
              bb[0] = std::min(bb[0], fx); bb[1] = std::min(bb[1], fy);
              bb[2] = std::max(bb[2], fx); bb[3] = std::max(bb[3], fy);
            }
          } else {
            floor_[2 * i] = floor_[2 * i + 1] = kNaNf;
            sfloor_[i] = kInf;
          }
        }
      }
    }
  }
  for (int k = 0; k < 4; ++k) range_bbox_[k] = bb[k];
  az_min_ = 1e9;
  az_max_ = -1e9;
  for (size_t i = 0; i < n; ++i) {
    const double az = std::atan2(dir_[3 * i + 1], dir_[3 * i]);
    az_min_ = std::min(az_min_, az);
    az_max_ = std::max(az_max_, az);
  }
  az_min_ -= 0.01;
  az_max_ += 0.01;
  // Pixel-corner lattice for the footprints.
  const int W1 = w_ + 1, H1 = h_ + 1;
  std::vector<double> cf(2 * static_cast<size_t>(W1) * H1);
  std::vector<char> cok(static_cast<size_t>(W1) * H1);
  warm_row = {0, 0};
  for (int v = 0; v < H1; ++v) {
    cv::Point2d warm = warm_row;
    for (int u = 0; u < W1; ++u) {
      const cv::Vec3d d = ray({u - 0.5, v - 0.5}, warm);
      if (u == 0) warm_row = warm;
      double s, fx, fy;
      const size_t i = static_cast<size_t>(v) * W1 + u;
      cok[i] = floor_hit(d, s, fx, fy) && s < 1e3;
      cf[2 * i] = cok[i] ? fx : 0;
      cf[2 * i + 1] = cok[i] ? fy : 0;
    }
  }
  const double rmax2 = std::max(in.cx + 0.5, w_ - 0.5 - in.cx) * std::max(in.cx + 0.5, w_ - 0.5 - in.cx) +
                       std::max(in.cy + 0.5, h_ - 0.5 - in.cy) * std::max(in.cy + 0.5, h_ - 0.5 - in.cy);
  for (int v = 0; v < h_; ++v)
    for (int u = 0; u < w_; ++u) {
      const size_t a = static_cast<size_t>(v) * W1 + u, b = a + 1, c = a + W1, d = c + 1;
      float* J = &jac_[4 * (static_cast<size_t>(v) * w_ + u)];
      if (cok[a] && cok[b] && cok[c] && cok[d]) {
        J[0] = static_cast<float>(0.5 * (cf[2 * b] - cf[2 * a] + cf[2 * d] - cf[2 * c]));          // dx/du
        J[1] = static_cast<float>(0.5 * (cf[2 * c] - cf[2 * a] + cf[2 * d] - cf[2 * b]));          // dx/dv
        J[2] = static_cast<float>(0.5 * (cf[2 * b + 1] - cf[2 * a + 1] + cf[2 * d + 1] - cf[2 * c + 1]));  // dy/du
        J[3] = static_cast<float>(0.5 * (cf[2 * c + 1] - cf[2 * a + 1] + cf[2 * d + 1] - cf[2 * b + 1]));  // dy/dv
      } else {
        J[0] = J[3] = 10.0f;
        J[1] = J[2] = 0.0f;
      }
      const double du = u - in.cx, dv = v - in.cy;
      vignette_[static_cast<size_t>(v) * w_ + u] = static_cast<float>((du * du + dv * dv) / rmax2);
    }
}

Vec2 sim_led_world(const SimScene& scene, const Pose2& pose, int i) {
  return pose.apply({scene.leds.x, scene.leds.y - i * scene.leds.spacing});
}

cv::Mat SimRenderer::radiance(const SimScene& sc, const std::vector<Pose2>& poses_in, double capture_time,
                              SimRenderStats* stats) const {
  double hits[kLed + 4] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  std::vector<Pose2> poses = poses_in;
  if (poses.empty()) poses.push_back(Pose2{});
  const int S = ss_ * ss_;
  const int M = static_cast<int>(poses.size());
  // Motion blur: the exposure poses are spread over the subsamples of K passes, so that each
  // pass renders S different instants (one per subsample) at the cost of one.
  const int K = (M + S - 1) / S;
  const float inv_s = 1.0f / (S * static_cast<float>(K));
  cv::Mat out(h_, w_, CV_32F, cv::Scalar(0));
  const cv::Vec3d o = cam_.origin();
  const double exposure = sc.sensor.exposure_time;

  for (int k = 0; k < K; ++k) {
    std::vector<int> qpose(S);
    for (int q = 0; q < S; ++q) qpose[q] = M == 1 ? 0 : std::min(M - 1, static_cast<int>((static_cast<long>(k) * S + q) * M / (static_cast<long>(K) * S)));
    const bool moving = qpose.front() != qpose.back();
    const Pose2& P = poses[qpose[S / 2]];
    const double c = std::cos(P.theta), s = std::sin(P.theta);
    std::vector<double> qc(S), qs(S);
    for (int q = 0; q < S; ++q) {
      qc[q] = std::cos(poses[qpose[q]].theta);
      qs[q] = std::sin(poses[qpose[q]].theta);
    }
    // The world bbox of the view (within the clutter range), over the poses of this pass.
    Box view{1e18, 1e18, -1e18, -1e18};
    for (int q = 0; q < S; ++q)
      for (int corner = 0; corner < 4; ++corner) {
        const Vec2 p = poses[qpose[q]].apply({range_bbox_[(corner & 1) ? 2 : 0], range_bbox_[(corner & 2) ? 3 : 1]});
        view.x0 = std::min(view.x0, p.x); view.y0 = std::min(view.y0, p.y);
        view.x1 = std::max(view.x1, p.x); view.y1 = std::max(view.y1, p.y);
      }
    FrameScene fs;
    fs.sc = &sc;
    fs.grout_varies = sc.floor.grout_varies();
    fs.checker = sc.floor.checker_contrast != 0;
    fs.hits = hits;
    fs.bx0 = view.x0;
    fs.by0 = view.y0;
    fs.bcell = 0.25;
    fs.bnx = std::max(1, static_cast<int>(std::ceil((view.x1 - view.x0) / fs.bcell)));
    fs.bny = std::max(1, static_cast<int>(std::ceil((view.y1 - view.y0) / fs.bcell)));
    fs.bins.assign(static_cast<size_t>(fs.bnx) * fs.bny, {});
    auto code = [](ItemKind k, size_t i) { return (static_cast<std::uint32_t>(k) << 24) | static_cast<std::uint32_t>(i); };
    for (const auto& st : sc.stains) {
      const Box b{st.x - st.radius, st.y - st.radius, st.x + st.radius, st.y + st.radius};
      if (!view.overlaps(b)) continue;
      fs.bin(code(kStain, fs.stains.size()), b);
      fs.stains.push_back(&st);
    }
    for (const auto& st : sc.streaks) {
      // Bounding box of the arc (ends and the axis crossings inside it), padded by the width.
      StreakP p{&st, {1e18, 1e18, -1e18, -1e18}};
      auto add = [&](double a) {
        const double x = st.cx + st.radius * std::cos(a), y = st.cy + st.radius * std::sin(a);
        p.box = {std::min(p.box.x0, x), std::min(p.box.y0, y), std::max(p.box.x1, x), std::max(p.box.y1, y)};
      };
      add(st.a0);
      add(st.a1);
      for (int q = -8; q <= 8; ++q) {
        const double a = q * 0.5 * kPi;
        if (a > st.a0 && a < st.a1) add(a);
      }
      const double pad = st.width + 0.02;
      p.box = {p.box.x0 - pad, p.box.y0 - pad, p.box.x1 + pad, p.box.y1 + pad};
      if (!view.overlaps(p.box)) continue;
      fs.bin(code(kStreak, fs.streaks.size()), p.box);
      fs.streaks.push_back(p);
    }
    for (const auto& st : sc.strips) {
      StripP p;
      p.s = &st;
      p.wood = st.kind == "wood";
      p.metal = st.kind == "metal";
      p.len = std::sqrt((st.x1 - st.x0) * (st.x1 - st.x0) + (st.y1 - st.y0) * (st.y1 - st.y0));
      if (p.len < 1e-9) continue;
      p.ux = (st.x1 - st.x0) / p.len;
      p.uy = (st.y1 - st.y0) / p.len;
      p.hw = 0.5 * st.width;
      p.box = {std::min(st.x0, st.x1) - st.width, std::min(st.y0, st.y1) - st.width,
               std::max(st.x0, st.x1) + st.width, std::max(st.y0, st.y1) + st.width};
      if (!view.overlaps(p.box)) continue;
      fs.bin(code(kStrip, fs.strips.size()), p.box);
      fs.strips.push_back(p);
    }
    for (const auto& t : sc.tarps) {
      if (t.corners.size() < 3) continue;
      TarpP p;
      p.t = &t;
      p.p = t.corners;
      double area = 0;
      for (size_t i = 0; i < p.p.size(); ++i) {
        const Vec2 &a = p.p[i], &b = p.p[(i + 1) % p.p.size()];
        area += a.x * b.y - b.x * a.y;
      }
      if (area < 0) std::reverse(p.p.begin(), p.p.end());
      p.box = {1e18, 1e18, -1e18, -1e18};
      for (size_t i = 0; i < p.p.size(); ++i) {
        const Vec2 &a = p.p[i], &b = p.p[(i + 1) % p.p.size()];
        const double ex = b.x - a.x, ey = b.y - a.y, L = std::max(std::sqrt(ex * ex + ey * ey), 1e-12);
        const Vec2 nn{ey / L, -ex / L};  // outward for a CCW polygon
        p.n.push_back(nn);
        p.c.push_back(nn.x * a.x + nn.y * a.y);
        p.box.x0 = std::min(p.box.x0, a.x); p.box.y0 = std::min(p.box.y0, a.y);
        p.box.x1 = std::max(p.box.x1, a.x); p.box.y1 = std::max(p.box.y1, a.y);
      }
      for (int q = 0; q < 3; ++q) {
        const std::uint64_t h = sim_hash(t.seed, static_cast<std::uint64_t>(q));
        const double a = 2 * kPi * u01(h);
        p.dir[q][0] = std::cos(a);
        p.dir[q][1] = std::sin(a);
        p.freq[q] = 2 * kPi / (0.08 + 0.35 * u01(sim_hash(h)));
        p.phase[q] = 2 * kPi * u01(sim_hash(h ^ 0x55));
      }
      const Box b{p.box.x0 - 0.05, p.box.y0 - 0.05, p.box.x1 + 0.05, p.box.y1 + 0.05};
      if (!view.overlaps(b)) continue;
      fs.bin(code(kTarp, fs.tarps.size()), b);
      fs.tarps.push_back(std::move(p));
    }
    for (const auto& m : sc.marks) {
      const Box b{m.x - m.size, m.y - m.size, m.x + m.size, m.y + m.size};
      if (!view.overlaps(b)) continue;
      fs.bin(code(kMark, fs.marks.size()), b);
      fs.marks.push_back(&m);
    }
    for (int i = 0; i < sc.leds.count; ++i) {
      const Vec2 lp = sim_led_world(sc, P, i);
      fs.leds.push_back(lp);
      const double rr = sc.leds.radius + 0.05;
      fs.bin(code(kLed, static_cast<size_t>(i)), {lp.x - rr, lp.y - rr, lp.x + rr, lp.y + rr});
      // Fraction of the exposure during which bit i of the counter is on.
      const int N = 64;
      int on = 0;
      for (int q = 0; q < N; ++q) {
        const double t = capture_time + exposure * ((q + 0.5) / N - 0.5);
        const auto cnt = static_cast<long long>(std::floor(t / sc.leds.period + 1e-9));
        if (cnt >= 0 && ((cnt >> i) & 1)) ++on;
      }
      const double f = static_cast<double>(on) / N;
      fs.led_level.push_back(static_cast<float>(sc.leds.off_brightness + f * (sc.leds.on_brightness - sc.leds.off_brightness)));
    }
    // Walls in the robot frame of each subsample's pose, culled to those ahead within the
    // camera's horizontal field of view.
    std::vector<std::vector<WallR>> qwalls(S);
    for (int q = 0; q < S; ++q) {
      if (q > 0 && qpose[q] == qpose[q - 1]) {
        qwalls[q] = qwalls[q - 1];
        continue;
      }
      const Pose2 inv = poses[qpose[q]].inverse();
      for (const auto& w : sc.walls) {
        Vec2 a = inv.apply({w.x0, w.y0}), b = inv.apply({w.x1, w.y1});
        const WallR r{&w, a.x, a.y, b.x - a.x, b.y - a.y, std::sqrt((b.x - a.x) * (b.x - a.x) + (b.y - a.y) * (b.y - a.y)),
                      static_cast<float>(a.x - o[0]), static_cast<float>(a.y - o[1]), static_cast<float>(b.x - a.x),
                      static_cast<float>(b.y - a.y), static_cast<float>(w.height),
                      (b.x - a.x) * (o[1] - a.y) - (b.y - a.y) * (o[0] - a.x) > 0 ? 1.0f : -1.0f};
        // Clip to the half plane ahead of the camera, then compare azimuths with the view's.
        const double xmin = o[0] + 0.01;
        if (a.x < xmin && b.x < xmin) continue;
        if (a.x < xmin) a = {xmin, a.y + (b.y - a.y) * (xmin - a.x) / (b.x - a.x)};
        if (b.x < xmin) b = {xmin, b.y + (a.y - b.y) * (xmin - b.x) / (a.x - b.x)};
        const double za = std::atan2(a.y - o[1], a.x - o[0]), zb = std::atan2(b.y - o[1], b.x - o[0]);
        if (std::max(za, zb) < az_min_ || std::min(za, zb) > az_max_) continue;
        qwalls[q].push_back(r);
      }
    }
    const float fov_foot = static_cast<float>(1.0 / (cam_.intrinsics().fx * ss_));
    const bool pattern = sc.floor.has_pattern();
    const Vec2 cam_world = P.apply({o[0], o[1]});
    const FloorView floor_view{cam_world.x, cam_world.y, o[2]};
    const Pose2 &Pf = poses.front(), &Pb = poses.back();
    const double cf = std::cos(Pf.theta), sf0 = std::sin(Pf.theta), cb = std::cos(Pb.theta), sb = std::sin(Pb.theta);

    for (int v = 0; v < h_; ++v) {
      float* orow = out.ptr<float>(v);
      for (int u = 0; u < w_; ++u) {
        const size_t pix = static_cast<size_t>(v) * w_ + u;
        const float* J = &jac_[4 * pix];
        // World footprint half-extents of one sample.
        const float j00 = static_cast<float>(c * J[0] - s * J[2]), j01 = static_cast<float>(c * J[1] - s * J[3]);
        const float j10 = static_cast<float>(s * J[0] + c * J[2]), j11 = static_cast<float>(s * J[1] + c * J[3]);
        const float hx = std::max(0.5f * (std::abs(j00) + std::abs(j01)) / ss_, 1e-5f);
        const float hy = std::max(0.5f * (std::abs(j10) + std::abs(j11)) / ss_, 1e-5f);
        // World points of the floor samples (each at its own instant's pose).
        double wxs[64], wys[64];
        double mx = 0, my = 0;
        int cnt = 0;
        for (int q = 0; q < S; ++q) {
          const size_t i = pix * S + q;
          if (!std::isfinite(sfloor_[i])) continue;
          const Pose2& Pq = poses[qpose[q]];
          const double fx = floor_[2 * i], fy = floor_[2 * i + 1];
          wxs[q] = Pq.x + qc[q] * fx - qs[q] * fy;
          wys[q] = Pq.y + qs[q] * fx + qc[q] * fy;
          mx += wxs[q];
          my += wys[q];
          ++cnt;
        }
        // The fine floor texture once per pixel, at the mean of its floor samples, low-passed over
        // the pixel's footprint and the motion during the exposure.
        float texture = 0, grout_gain = 1.0f;
        if (cnt > 0) {
          float tex_fp = 2 * ss_ * std::max(hx, hy);
          if (moving) {
            const size_t i = pix * S;
            const double fx = floor_[2 * i], fy = floor_[2 * i + 1];
            if (std::isfinite(fx)) {
              const double ax = Pf.x + cf * fx - sf0 * fy, ay = Pf.y + sf0 * fx + cf * fy;
              const double bx = Pb.x + cb * fx - sb * fy, by = Pb.y + sb * fx + cb * fy;
              tex_fp = std::max(tex_fp, static_cast<float>(std::sqrt((ax - bx) * (ax - bx) + (ay - by) * (ay - by)) / K));
            }
          }
          texture = floor_texture(sc.floor, mx / cnt, my / cnt, tex_fp);
          if (pattern) {
            const FloorPixel fpx = floor_pattern(sc.floor, sc.grid, floor_view, mx / cnt, my / cnt, tex_fp);
            texture += fpx.add;
            grout_gain = fpx.grout_gain;
          }
        }
        float acc = 0;
        for (int q = 0; q < S; ++q) {
          const size_t i = pix * S + q;
          const float sf = sfloor_[i];
          // Walls.
          float sbest = sf;
          const WallR* hit = nullptr;
          double along = 0, zhit = 0;
          const std::vector<WallR>& walls = qwalls[q];
          if (!walls.empty()) {
            const float dx = dir_[3 * i], dy = dir_[3 * i + 1], dz = dir_[3 * i + 2];
            const bool on_floor = std::isfinite(sf);
            const float flx = floor_[2 * i], fly = floor_[2 * i + 1];
            for (const WallR& w : walls) {
              // A floor point on the camera's side of the wall's line: the ray reaches the floor
              // before the wall's plane.
              if (on_floor && (w.exf * (fly - w.ayf - static_cast<float>(o[1])) -
                               w.eyf * (flx - w.axf - static_cast<float>(o[0]))) * w.cam_side > 0)
                continue;
              // Ray o + t d against the foot segment a + q e: t = nt / den, q = nq / den, tested
              // without dividing until the hit is known to be nearer.
              float den = dx * w.eyf - dy * w.exf;
              float nt = w.axf * w.eyf - w.ayf * w.exf;
              float nq = w.axf * dy - w.ayf * dx;
              if (den < 0) {
                den = -den;
                nt = -nt;
                nq = -nq;
              }
              if (!(den > 1e-12f) || nt <= 0 || nt >= sbest * den || nq < 0 || nq > den) continue;
              const float t = nt / den;
              const float z = static_cast<float>(o[2]) + t * dz;
              if (z < 0 || z > w.hf) continue;
              sbest = t;
              hit = &w;
              along = (nq / den) * w.len;
              zhit = z;
            }
          }
          if (hit) {
            acc += shade_wall(*hit->w, along, zhit, sbest * fov_foot);
            hits[kLed + 1] += 1;
          } else if (std::isfinite(sf)) {
            acc += shade_floor(fs, wxs[q], wys[q], hx, hy, sf < kClutterRange, texture, grout_gain);
          } else {
            acc += static_cast<float>(sc.background);
          }
        }
        orow[u] += acc * inv_s;
      }
    }
  }
  if (stats) {
    const double total = static_cast<double>(S) * K * w_ * h_;
    stats->stains = hits[kStain] / total;
    stats->streaks = hits[kStreak] / total;
    stats->tape = hits[kStrip] / total;
    stats->wood = hits[kLed + 2] / total;
    stats->tarp = hits[kTarp] / total;
    stats->marks = hits[kMark] / total;
    stats->leds = hits[kLed] / total;
    stats->walls = hits[kLed + 1] / total;
    stats->metal = hits[kLed + 3] / total;
  }
  return out;
}

Json SimRenderStats::to_json() const {
  Json j = Json::object();
  const std::pair<const char*, double> kinds[] = {{"stains", stains}, {"streaks", streaks}, {"tape", tape},
                                                  {"wood", wood},     {"tarp", tarp},       {"walls", walls},
                                                  {"marks", marks},   {"leds", leds},       {"metal", metal}};
  for (const auto& [name, f] : kinds)
    if (f > 0) j[name] = std::round(f * 1e5) / 1e5;
  return j;
}

cv::Mat SimRenderer::render(const SimScene& sc, const std::vector<Pose2>& poses, const SimRenderOptions& opt,
                            SimRenderStats* stats) const {
  cv::Mat L = radiance(sc, poses, opt.capture_time, stats);
  if (sc.sensor.psf_sigma > 0) cv::GaussianBlur(L, L, cv::Size(0, 0), sc.sensor.psf_sigma, sc.sensor.psf_sigma, cv::BORDER_REFLECT);
  const SimSensor& sn = sc.sensor;
  std::mt19937_64 rng(sim_hash(opt.noise_seed, 0x4E015Eu));
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  cv::Mat out(h_, w_, CV_8U);
  const float gains[3] = {static_cast<float>(sn.gain_r), static_cast<float>(sn.gain_g), static_cast<float>(sn.gain_b)};
  for (int v = 0; v < h_; ++v) {
    const float* lr = L.ptr<float>(v);
    unsigned char* orow = out.ptr<unsigned char>(v);
    for (int u = 0; u < w_; ++u) {
      const float vig = 1.0f - static_cast<float>(sn.vignetting) * vignette_[static_cast<size_t>(v) * w_ + u];
      float dn = 255.0f * static_cast<float>(sn.gain) * lr[u] * vig;
      if (opt.bayer) dn *= gains[bayer_channel(u, v)];
      if (opt.noise) {
        const float var = static_cast<float>(sn.shot_noise) * std::max(dn, 0.0f) +
                          static_cast<float>(sn.read_noise * sn.read_noise);
        dn += std::sqrt(var) * gauss(rng);
      }
      const float r = std::nearbyint(dn);
      orow[u] = static_cast<unsigned char>(r < 0 ? 0 : (r > 255 ? 255 : r));
    }
  }
  return out;
}

cv::Mat render_frame(const SimScene& scene, const Pose2& pose, const SimRenderOptions& opt) {
  SimRenderer r(scene.camera, scene.supersample);
  return r.render(scene, {pose}, opt);
}

}  // namespace tileloc
