#pragma once
// Lengths that follow the tile. The matcher's and the credibility test's length defaults
// (smoothing, inlier bands, photometric windows, rival separations, ...) were chosen on 12 in
// tiles and are really fractions of the tile: each is written as its value at that reference
// tile and scaled by the tile's period over 12 in, so that a 12 in tile gets exactly the value
// it always had and a 34 mm chessboard square or a 0.6 m tile its share.
#include <algorithm>
#include <cmath>
#include <limits>

#include "tileloc/core/geometry.hpp"
#include "tileloc/core/units.hpp"

namespace tileloc {

inline constexpr double kReferenceTile = 12 * kInch;  // m

// An option length that follows the tile: NaN, replaced by the option's tile_length() when the
// tile is known (an explicit value, even 0, is kept).
inline constexpr double kFromTile = std::numeric_limits<double>::quiet_NaN();
inline bool from_tile(double v) { return std::isnan(v); }

// A length of `at_reference` metres at the 12 in tile, for a tile of `period` metres.
inline double tile_length(double at_reference, double period) { return at_reference * (period / kReferenceTile); }

// The period the matcher's lengths follow: the tile's shorter side (a rectangular tile's grout
// lines are no wider along its long side).
inline double tile_side(const TileGrid& g) { return std::min(g.period_x, g.period_y); }

}  // namespace tileloc
