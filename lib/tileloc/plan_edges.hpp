#pragma once
// The interface between tileplan (producer) and tilematch (consumer): the edge points of one
// frame in the plan view, in robot-frame metres. The in-process fast path hands this struct over
// directly; between tools it travels as a plan-view edge image (PGM, one byte of edge strength per
// cell, 0 = no edge) plus the plan geometry in the record's "plan" object.
#include <vector>

#include <opencv2/core.hpp>

#include "tileloc/geometry.hpp"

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
// pixel value / 255 as weight.
PlanEdges plan_edges_from_image(const cv::Mat& edge_image, const PlanGeometry& plan);
// Points -> plan-view edge image (weights clamped to [0, 1], scaled to 1..255; max per cell),
// into img, whose buffer is reused when it already has the size (a tool writing one image per
// frame then touches no fresh memory).
void plan_edges_to_image(const PlanEdges& edges, cv::Mat& img);

}  // namespace tileloc
