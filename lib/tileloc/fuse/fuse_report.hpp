#pragma once
// What tilefuse says about a run after fusing it: the counts, the largest steps and corrections
// of the fused trajectory, its errors against the truth when there is one, and the trajectory
// picture (tilefuse --report, --plot, --truth).
#include <optional>
#include <string>

#include "tileloc/fuse/fusion.hpp"
#include "tileloc/io/odometry.hpp"
#include "tileloc/io/records.hpp"

namespace tileloc {

// The report object (tilefuse(1), --report); logs the counts and, with a truth, the errors. With
// plot_path non-empty also writes the trajectory picture there.
Json fuse_report(const FuseRun& run, const std::optional<OdometryTrack>& truth, const std::string& plot_path);

}  // namespace tileloc
