#pragma once
// Pictures of a match (tilematch --overlay): the plan view with the matched grid drawn over the
// edge points (x-family lines red, y-family lines green, as in the thesis's figures 42 and 44),
// and a heat map of the two mod spaces.
#include <opencv2/core.hpp>

#include "tileloc/match/match.hpp"

namespace tileloc {

// BGR image of the plan view (plan.rows() x plan.cols()): edge points white on black (brightness
// = weight), the matched x lines (world x = const) red and y lines (world y = const) green.
// A result without offsets (no match) shows the edge points only.
cv::Mat match_overlay(const PlanEdges& edges, const MatchResult& r, const MatchOptions& o);

// BGR heat map of the mod spaces kept in the result (MatchOptions::keep_modspace): x family on
// the left, y family on the right, one row per heading bin (top = window start), one column per
// r bin, each cell `scale` pixels; the chosen heading row and offsets are marked with white ticks.
// Returns an empty image when the result has no mod spaces.
cv::Mat modspace_heatmap(const MatchResult& r, int scale = 4);

}  // namespace tileloc
