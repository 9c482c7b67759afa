#pragma once
// Filling the dense CalibTable from averaged points (tilecalib build), two ways:
//  - bilinear: the thesis's method, bilinear interpolation inside each tile-corner quad whose four
//    corners were picked (inverse bilinear per quad for image -> floor);
//  - model: the fitted planar model (planar_model.hpp), used to interpolate and to extrapolate a
//    little past the outer picked points.
#include <optional>
#include <string>

#include "tileloc/calib/picks.hpp"
#include "tileloc/calib/planar_model.hpp"
#include "tileloc/calib/table.hpp"

namespace tileloc {

enum class CalibMethod { bilinear, model };
const char* method_name(CalibMethod m);
CalibMethod parse_method(const std::string& s);  // throws UsageError

struct BuildOptions {
  CalibMethod method = CalibMethod::model;
  PlanGeometry plan;
  TileGrid grid;      // periods = spacing of the corner grid used by the bilinear method
  int image_width = 0, image_height = 0;  // 0 = from the snapshots (or 640x480 when unknown)
  double extrapolate = 0.15;  // model: how far past the convex hull of the points [m]
  FitOptions fit;
};

struct BuildResult {
  CalibTable table;
  std::optional<PlanarModel> model;
  FitReport fit;
  int quads = 0;               // bilinear: complete quads
  int off_grid_points = 0;     // bilinear: points not on the corner grid (ignored by it)
};

// Builds the dense table from averaged points. Throws InputError when there are too few points
// for the method (bilinear: no complete quad; model: fewer than 8 points).
BuildResult build_calibration(const PointSet& points, const BuildOptions& opt);

}  // namespace tileloc
