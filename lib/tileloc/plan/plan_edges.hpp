#pragma once
// The interface between tileplan (producer) and tilematch (consumer): the edge points of one
// frame in the plan view, in robot-frame metres. The in-process fast path hands this struct over
// directly; between tools it travels as a plan-view edge image (PGM, one byte of edge strength per
// cell, 0 = no edge) plus the plan geometry in the record's "plan" object.
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/core/geometry.hpp"

namespace tileloc {

struct EdgePoint {
  float x = 0, y = 0;  // robot frame, metres
  float w = 1;         // vote weight (edge strength, or 1 when unweighted)
};

struct PlanEdges {
  PlanGeometry plan;            // the plan-view area the points lie in
  std::vector<EdgePoint> points;
  // Per point (when PlanOptions::gradients): the floor-frame direction in which the image grows
  // brighter at the point (any scale); empty otherwise.
  std::vector<cv::Vec2f> gradient;
};

// Plan-view edge image (CV_8UC1, plan.rows() x plan.cols()) -> points at the cell centres, with the
// pixel value / 255 as weight. With a gradient image of the same size (plan_edges_to_image), the
// points carry the gradient directions it holds (unit vectors; (0, 0) where it holds none).
PlanEdges plan_edges_from_image(const cv::Mat& edge_image, const PlanGeometry& plan,
                                const cv::Mat* gradient_image = nullptr);
// Points -> plan-view edge image (weights clamped to [0, 1], scaled to 1..255; max per cell),
// into img, whose buffer is reused when it already has the size (a tool writing one image per
// frame then touches no fresh memory). With gradient_image and points that carry gradients, it
// also gets, per cell, the direction of the gradient of the point that set the cell's strength
// (the first of the strongest), as 1 + round(254 (angle + pi) / 2 pi) mod 254, angle =
// atan2(gy, gx) in the robot frame (1.4 degree steps); 0 = none.
void plan_edges_to_image(const PlanEdges& edges, cv::Mat& img, cv::Mat* gradient_image = nullptr);

}  // namespace tileloc
