#pragma once
// Edge detectors for the floor-tile pipeline (thesis 4.3 and appendix B), all behind EdgeOptions.
//
// Strength scales (the thresholds are in these units):
//  sobel   : L2 magnitude of the 3x3 Sobel gradient, sqrt(gx^2 + gy^2); a clean step of height h
//            gray levels gives 4h, a one-pixel dark line of depth d gives 4d on each side.
//            Kept when low <= magnitude <= high: the grout lines are thin and faint, so the very
//            strongest gradients are usually clutter (walls, furniture, shadows' edges).
//  canny   : cv::Canny on the same Sobel gradient (L2), hysteresis thresholds low/high; strength =
//            the Sobel magnitude.
//  laplace : zero crossings of the 4-neighbour Laplacian (kernel [0 1 0; 1 -4 1; 0 1 0]); a crossing
//            between a pixel and its right or lower neighbour is kept when the jump of the
//            Laplacian across it is within [low, high]; the pixel nearer to zero is marked and
//            its strength is the jump.
//  wlv     : weighted local variance: the Gaussian-weighted (sigma wlv_sigma) standard deviation
//            of the gray levels around each pixel, kept within [low, high].
// One-pixel image borders are never edges (no full neighbourhood).
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/plan/edge_guard.hpp"

namespace tileloc {

enum class EdgeDetector { sobel, canny, laplace, wlv };
std::string to_string(EdgeDetector d);
// "sobel", "canny", "laplace", "wlv"; throws UsageError otherwise.
EdgeDetector parse_edge_detector(const std::string& s);

struct EdgeThresholds {
  double low = 0, high = 0;  // high = +inf: no upper bound
  // The automatic thresholds took the frame for a strong-edged floor (auto_threshold.hpp): no
  // upper bound (sobel, laplace, wlv) and no strong-edge guard.
  bool strong = false;
};
// The defaults, tuned on tilesim floors (thin low-contrast grout, strong speckle).
EdgeThresholds default_thresholds(EdgeDetector d);

struct EdgeOptions {
  EdgeDetector detector = EdgeDetector::sobel;
  // Gaussian pre-smoothing (sigma, pixels) before any detector; 0 = none. The tilesim floors'
  // speckle is at the pixel scale while the grid lines are long: smoothing at about 2 pixels
  // raised the share of edge points on the true lines markedly (see tileplan(1)).
  double smooth = 2.0;
  // Thresholds in the detector's strength units; NaN = the detector's default (or automatic).
  double low = std::numeric_limits<double>::quiet_NaN();
  double high = std::numeric_limits<double>::quiet_NaN();
  // Automatic thresholds from the frame's histogram of the detector's own response
  // (auto_threshold.hpp): low = auto_low_factor * median, high = auto_high_factor * median. The
  // median is a robust estimate of the speckle/noise level, so the thresholds follow exposure
  // and sensor noise. NaN factors: the detector's (auto_factors; sobel 2 and 5). An explicit
  // low/high overrides the automatic value of that bound.
  bool auto_threshold = true;
  double auto_low_factor = std::numeric_limits<double>::quiet_NaN();
  double auto_high_factor = std::numeric_limits<double>::quiet_NaN();
  // With automatic thresholds: a frame whose 0.8-quantile Sobel magnitude is above this times
  // its median is a strong-edged floor (the grid lines are its strongest edges): no upper
  // threshold and no guard. <= 0: never.
  double strong_edge_ratio = 2.6;
  double wlv_sigma = 1.0;  // Gaussian sigma of the weighted local variance, pixels
  // Gradient-direction filter (applied where the image->floor mapping is known, i.e. by
  // plan_edges): keep an edge pixel only when its gradient, mapped to the floor, is within
  // direction_tolerance of a grid-line normal, given the robot's heading relative to the grid.
  // <= 0: off. The heading is the robot's world theta (grid lines along world x and y).
  double direction_tolerance = 0;
  std::optional<double> heading;
  // Static mask, CV_8UC1 of the image size: nonzero = never floor (robot parts, walls).
  cv::Mat mask;
  // Strong-edge guard of the sobel detector (edge_guard.hpp): no edge within guard.radius pixels
  // of a gradient above guard.factor * high. Other detectors ignore it.
  EdgeGuardOptions guard;
  // Sobel only: thin edges. Of the pixels that pass, keep those whose gradient magnitude is a
  // maximum across the edge (non-maximum suppression along the gradient direction, quantized to
  // the 8 neighbours), each placed at the sub-pixel position of the maximum (a parabola through
  // the magnitudes of the pixel and its two neighbours along that direction). A smoothed edge
  // passes the thresholds over a band of 2-4 pixels whose extent the noise moves; its ridge is
  // one point per crossing, where the edge is.
  bool thin = false;
};

struct EdgeMap {
  cv::Mat strength;  // CV_32FC1, image size; 0 = no edge, else the detector's strength
  cv::Mat gx, gy;    // CV_16SC1 3x3 Sobel derivatives (for the direction filter)
  EdgeThresholds thresholds;  // what was applied
  long count = 0;             // nonzero pixels of strength
  // EdgeOptions::thin: the sub-pixel displacement (du, dv) of the edge from the pixel centre,
  // |du|, |dv| <= 0.5, of every nonzero pixel of strength in row-major order; empty otherwise.
  bool thin = false;
  std::vector<cv::Vec2f> offset;
};

// The pre-smoothed image the detectors work on (gray itself when o.smooth <= 0).
cv::Mat smooth_for_edges(const cv::Mat& gray, const EdgeOptions& o);
// The same into buf (its buffer reused when it has the size): returns buf, or gray itself when
// o.smooth <= 0.
const cv::Mat& smooth_for_edges(const cv::Mat& gray, const EdgeOptions& o, cv::Mat& buf);
// The thresholds detect_edges() would use for this frame (defaults, explicit or automatic).
EdgeThresholds resolve_thresholds(const cv::Mat& gray, const EdgeOptions& o);
// The same on an image already passed through smooth_for_edges().
EdgeThresholds resolve_thresholds_smoothed(const cv::Mat& smoothed, const EdgeOptions& o);
// Automatic thresholds for sobel from a histogram of the Sobel magnitude (integer bins),
// strong-edge rule included. hist[m] = number of pixels with floor(magnitude) == m. (The frame
// histogram samples every fourth pixel of every second row, outside the mask.)
EdgeThresholds auto_thresholds(const std::vector<long>& hist, const EdgeOptions& o);

// Runs the selected detector on an 8-bit gray image. Throws InputError when the image is not
// CV_8UC1 or the mask has the wrong size/type.
EdgeMap detect_edges(const cv::Mat& gray, const EdgeOptions& o);
// The same into e, reusing its buffers when they have the size (and no other owner): fresh
// image-sized buffers per frame cost more in page faults than the detection itself.
void detect_edges_into(const cv::Mat& gray, const EdgeOptions& o, EdgeMap& e);

// EdgeOptions::thin for one passing pixel (u, v) with Sobel gradient (gu, gv): whether its
// magnitude is a maximum across the edge, i.e. along the gradient's octant (8 neighbours),
// mag(v, u) giving the neighbours' magnitudes; if so, *du_out, *dv_out get the sub-pixel
// displacement of the maximum (parabola through the three magnitudes), each at most 0.5. A
// plateau keeps its first pixel along the direction. detect_edges and plan_edges' fused pass
// share it, so that they keep the same points.
template <class Mag>
inline bool ridge_offset(int u, int v, float gu, float gv, const Mag& mag, float* du_out, float* dv_out) {
  constexpr float kTan225 = 0.41421356f;  // tan(22.5 deg): the octant picks the neighbour pair
  const float au = gu < 0 ? -gu : gu, av = gv < 0 ? -gv : gv;
  int du = 0, dv = 0;
  if (av <= kTan225 * au)
    du = 1;
  else if (au <= kTan225 * av)
    dv = 1;
  else
    du = 1, dv = (gu > 0) == (gv > 0) ? 1 : -1;
  const float m0 = std::sqrt(gu * gu + gv * gv), mp = mag(v + dv, u + du), mm = mag(v - dv, u - du);
  if (!(m0 > mm && m0 >= mp)) return false;
  const float curv = mm - 2 * m0 + mp;
  float t = curv < 0 ? 0.5f * (mm - mp) / curv : 0.0f;
  t = t < -0.5f ? -0.5f : (t > 0.5f ? 0.5f : t);
  *du_out = t * static_cast<float>(du);
  *dv_out = t * static_cast<float>(dv);
  return true;
}

// The grid-direction test of the direction filter.
class DirectionFilter {
 public:
  DirectionFilter() = default;
  // heading: robot world theta; tolerance (rad, in (0, pi/4)): allowed angle between a floor
  // gradient and the nearest grid normal.
  DirectionFilter(double heading, double tolerance);
  bool enabled() const { return enabled_; }
  // g: gradient direction in robot-frame floor coordinates (any scale, any sign).
  bool keep(double gx_floor, double gy_floor) const {
    if (!enabled_) return true;
    // rotate into the grid frame (world axes): grid normals are the coordinate axes there
    const double a = c_ * gx_floor - s_ * gy_floor, b = s_ * gx_floor + c_ * gy_floor;
    const double aa = a < 0 ? -a : a, bb = b < 0 ? -b : b;
    return (aa < bb ? aa : bb) <= tan_tol_ * (aa < bb ? bb : aa);
  }
  // Image gradient (gu, gv) at a pixel whose local image->floor Jacobian is
  // J = [dx/du dx/dv; dy/du dy/dv]: floor gradient = J^-T (gu, gv) (up to the factor 1/det J).
  bool keep_image_gradient(double gu, double gv, double xu, double xv, double yu, double yv) const {
    if (!enabled_) return true;
    return keep(yv * gu - yu * gv, -xv * gu + xu * gv);
  }

 private:
  bool enabled_ = false;
  double c_ = 1, s_ = 0, tan_tol_ = 0;
};

}  // namespace tileloc
