#pragma once
// Lengths that follow the tile. The matcher's and the credibility test's length defaults
// (smoothing, inlier bands, photometric windows, rival separations, ...) were chosen on 12 in
// tiles and are really fractions of the tile: each is written as its value at that reference
// tile and scaled by the tile's period over 12 in (smaller tiles only, see tile_length()), so
// that a 12 in tile gets exactly the value it always had and a 34 mm chessboard square its share.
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

// A length of `at_reference` metres at the 12 in tile, for a tile of `period` metres: scaled down
// with smaller tiles, kept for larger ones. What these lengths measure (a grout line's two edges
// after blur, the fit's reach around them) must stay well inside the tile, so they shrink with
// it; but grout lines and blur do not widen with the tile, and scaled up they took in clutter:
// on tilesim 0.5 m floors (noise and distracters presets, seed 9, 99 frames with a noise below
// 8 DN) scaling up left 12 frames off by more than 1/2 in or 0.5 deg and 6 falsely trusted,
// keeping the 12 in values 5 and 1.
inline double tile_length(double at_reference, double period) {
  return period < kReferenceTile ? at_reference * (period / kReferenceTile) : at_reference;
}

// The period the matcher's lengths follow: the tile's shorter side (a rectangular tile's grout
// lines are no wider along its long side).
inline double tile_side(const TileGrid& g) { return std::min(g.period_x, g.period_y); }

}  // namespace tileloc
