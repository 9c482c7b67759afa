#pragma once
// Windowed Hough transform over plan-view edge points (thesis section 4.5), in integer
// arithmetic so that results are bit-identical everywhere:
//   rho = x cos(phi) + y sin(phi)      (robot frame, metres; phi = normal angle of the line)
// Only a window of normal angles phi_k = phi0 + k*dphi (k = 0..n-1) is voted; the rho axis is
// binned absolutely: bin b covers [b*rho_step, (b+1)*rho_step), so bins line up with the mod-space
// partitions [n*P, (n+1)*P) when rho_step = P / (integer).
//
// Speed: the points are quantized once to int16 pairs (HoughPoints); each vote is one 16-bit
// multiply-add pair (SSE2 pmaddwd, 4 points per instruction) plus one histogram increment, with
// four interleaved sub-histograms so that runs of equal bins do not stall on store forwarding.
#include <cstdint>
#include <vector>

#include "tileloc/plan/plan_edges.hpp"

namespace tileloc {

// Edge points quantized for voting: coordinates in units of q metres (int16), weights 1..255.
struct HoughPoints {
  double q = 0;                // metres per unit
  std::vector<int16_t> xy;     // interleaved x0, y0, x1, y1, ...
  std::vector<uint16_t> w;     // vote weight per point (1 when unweighted)
  bool unit_weights = true;    // all weights are 1 (faster voting)
  int16_t xq_min = 0, xq_max = 0, yq_min = 0, yq_max = 0;  // bounding box of the quantized points
  size_t size() const { return w.size(); }
};

// Quantizes the points (weighted: w scaled so that the largest weight is 255; points with
// weight <= 0 are dropped). Points outside the plan geometry (by more than a cell) are dropped.
HoughPoints quantize_points(const PlanEdges& edges, bool weighted);
// The same into out, its buffers reused.
void quantize_points(const PlanEdges& edges, bool weighted, HoughPoints& out);

// Every stride-th point (same quantization and bounding box).
HoughPoints subsample(const HoughPoints& pts, int stride);
void subsample(const HoughPoints& pts, int stride, HoughPoints& out);

struct HoughSpec {
  double phi0 = 0;       // normal angle of bin 0 (rad)
  double dphi = 0;       // step between angle bins (rad; may be negative)
  int nphi = 1;          // number of angle bins
  double rho_step = 0;   // rho bin width (m)
};

struct HoughWindow {
  HoughSpec spec;
  long rho_first = 0;        // absolute rho bin of column 0
  int nrho = 0;              // number of rho bins
  std::vector<uint32_t> votes;  // nphi x nrho, row k = angle phi0 + k*dphi
  double phi(int k) const { return spec.phi0 + spec.dphi * k; }
  uint32_t at(int k, int j) const { return votes[static_cast<size_t>(k) * nrho + j]; }
  const uint32_t* row(int k) const { return votes.data() + static_cast<size_t>(k) * nrho; }
  // Centre of column j in metres.
  double rho_center(int j) const { return (static_cast<double>(rho_first + j) + 0.5) * spec.rho_step; }
};

// Votes every point into every angle bin of the window. Reuses `out`'s storage.
void hough_window(const HoughPoints& pts, const HoughSpec& spec, HoughWindow& out);
HoughWindow hough_window(const HoughPoints& pts, const HoughSpec& spec);

// Reference implementation in double precision (for tests): same binning, floor(rho / rho_step).
HoughWindow hough_window_reference(const PlanEdges& edges, const HoughSpec& spec, bool weighted);

}  // namespace tileloc
