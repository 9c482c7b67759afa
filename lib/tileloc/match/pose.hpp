#pragma once
// From grid measurements to a world pose, against a prior (thesis section 4.8). The tracking mode
// that supplies priors from odometry is track/tracker.hpp.
//
// Geometry: a world line x_w = ox + i Px seen from robot pose (tx, ty, theta) satisfies
//   x_r cos(-theta) + y_r sin(-theta) = ox + i Px - tx,
// and a line y_w = oy + j Py satisfies (normal angle 90 deg - theta)
//   x_r cos(pi/2 - theta) + y_r sin(pi/2 - theta) = oy + j Py - ty.
// So the mod-space offsets are r_x = (ox - tx) mod Px and r_y = (oy - ty) mod Py, and
// tx = ox - r_x + k Px with k chosen nearest the prior (likewise ty).

#include "tileloc/core/geometry.hpp"

namespace tileloc {

// The alias of `origin - offset + k * period` nearest `prior`.
double resolve_alias(double offset, double period, double origin, double prior);
// The mod-space offset of a world coordinate: (origin - t) mod period.
double grid_offset(double t, double period, double origin);

}  // namespace tileloc
