#include "tileloc/calib/camera.hpp"

#include <cmath>

namespace tileloc {

void CameraModel::update() {
  // Base orientation: camera x (right) = robot -y, camera y (down) = robot -z, camera z = robot x.
  const cv::Matx33d R0(0, 0, 1,
                       -1, 0, 0,
                       0, -1, 0);
  const double cy = std::cos(mount_.yaw), sy = std::sin(mount_.yaw);
  const double cp = std::cos(mount_.pitch), sp = std::sin(mount_.pitch);
  const double cr = std::cos(mount_.roll), sr = std::sin(mount_.roll);
  const cv::Matx33d Rz(cy, -sy, 0, sy, cy, 0, 0, 0, 1);
  // Pitch down positive: rotating about robot y by +pitch tips the x axis toward -z.
  const cv::Matx33d Ry(cp, 0, sp, 0, 1, 0, -sp, 0, cp);
  const cv::Matx33d Rroll(cr, -sr, 0, sr, cr, 0, 0, 0, 1);  // about the optical axis
  R_robot_cam_ = Rz * Ry * R0 * Rroll;
}

cv::Point2d LensDistortion::distort(cv::Point2d p) const {
  const double x = p.x, y = p.y, r2 = x * x + y * y;
  const double radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

cv::Point2d LensDistortion::undistort(cv::Point2d xd, cv::Point2d x) const {
  // Numeric Jacobian; the tolerance is far below a thousandth of a pixel at any focal length.
  for (int it = 0; it < 30; ++it) {
    const cv::Point2d d0 = distort(x);
    const cv::Point2d f = d0 - xd;
    if (f.x * f.x + f.y * f.y < 1e-26) break;
    const double h = 1e-7;
    const cv::Point2d fx = (distort({x.x + h, x.y}) - d0) * (1.0 / h);
    const cv::Point2d fy = (distort({x.x, x.y + h}) - d0) * (1.0 / h);
    const double det = fx.x * fy.y - fy.x * fx.y;
    if (std::abs(det) < 1e-15) break;
    x.x -= (fy.y * f.x - fy.x * f.y) / det;
    x.y -= (-fx.y * f.x + fx.x * f.y) / det;
  }
  return x;
}

cv::Point2d CameraModel::distort(cv::Point2d p) const { return in_.lens().distort(p); }
cv::Point2d CameraModel::undistort(cv::Point2d xd) const { return in_.lens().undistort(xd); }

bool CameraModel::project(const cv::Vec3d& p_robot, cv::Point2d& uv, double margin) const {
  const cv::Vec3d pc = R_robot_cam_.t() * (p_robot - origin());
  if (pc[2] <= 1e-9) return false;
  const cv::Point2d xn(pc[0] / pc[2], pc[1] / pc[2]);
  // Past the lens's usable field the polynomial folds back; refuse those points.
  const double r2 = xn.x * xn.x + xn.y * xn.y;
  if (r2 > 2.0) return false;
  if (in_.lens().radial_slope(r2) <= 0) return false;
  const cv::Point2d xd = distort(xn);
  uv = {in_.fx * xd.x + in_.cx, in_.fy * xd.y + in_.cy};
  return uv.x >= -0.5 - margin && uv.y >= -0.5 - margin && uv.x <= in_.width - 0.5 + margin &&
         uv.y <= in_.height - 0.5 + margin;
}

cv::Vec3d CameraModel::ray(cv::Point2d uv) const {
  const cv::Point2d xd((uv.x - in_.cx) / in_.fx, (uv.y - in_.cy) / in_.fy);
  const cv::Point2d xn = undistort(xd);
  cv::Vec3d d = R_robot_cam_ * cv::Vec3d(xn.x, xn.y, 1.0);
  return d / cv::norm(d);
}

bool CameraModel::pixel_to_floor(cv::Point2d uv, Vec2& floor) const {
  const cv::Vec3d d = ray(uv);
  if (d[2] >= -1e-9) return false;
  const double s = -mount_.z / d[2];
  floor = {mount_.x + s * d[0], mount_.y + s * d[1]};
  return true;
}

bool CameraModel::floor_to_pixel(Vec2 f, cv::Point2d& uv, double margin) const {
  return project(cv::Vec3d(f.x, f.y, 0.0), uv, margin);
}

Json CameraModel::to_json() const {
  return Json{{"width", in_.width}, {"height", in_.height}, {"fx", in_.fx}, {"fy", in_.fy},
              {"cx", in_.cx}, {"cy", in_.cy}, {"k1", in_.k1}, {"k2", in_.k2}, {"p1", in_.p1},
              {"p2", in_.p2}, {"k3", in_.k3},
              {"mount", {{"x", mount_.x}, {"y", mount_.y}, {"z", mount_.z}, {"yaw", mount_.yaw},
                         {"pitch", mount_.pitch}, {"roll", mount_.roll}}}};
}

CameraModel CameraModel::from_json(const Json& j) {
  CameraIntrinsics in;
  CameraMount m;
  auto get = [](const Json& o, const char* k, auto& v) {
    if (o.contains(k)) v = o.at(k).get<std::decay_t<decltype(v)>>();
  };
  get(j, "width", in.width); get(j, "height", in.height);
  get(j, "fx", in.fx); get(j, "fy", in.fy); get(j, "cx", in.cx); get(j, "cy", in.cy);
  get(j, "k1", in.k1); get(j, "k2", in.k2); get(j, "p1", in.p1); get(j, "p2", in.p2); get(j, "k3", in.k3);
  if (j.contains("mount")) {
    const Json& o = j.at("mount");
    get(o, "x", m.x); get(o, "y", m.y); get(o, "z", m.z);
    get(o, "yaw", m.yaw); get(o, "pitch", m.pitch); get(o, "roll", m.roll);
  }
  return CameraModel(in, m);
}

}  // namespace tileloc
