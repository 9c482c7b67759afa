#pragma once
// The ground truth of a recorded run (tilesim's truth.jsonl, tileloc-records(5)): the true pose
// at every frame ("kind": "frame", joined to the measurements by frame id) and at every odometry
// sample ("kind": "odom"), each with its time.
#include <map>
#include <optional>
#include <string>

#include "tileloc/core/geometry.hpp"
#include "tileloc/io/odometry.hpp"

namespace tileloc {

struct TruthRecords {
  std::map<long long, Pose2> frames;  // by frame id
  std::optional<Pose2> first_frame;   // the first frame record's pose (where a tracked run starts)
  OdometryTrack track;                // every record's pose by time (duplicate times: the first)
};

// Reads a truth file; relative paths resolve against root. Throws InputError naming file, line
// and field (a record without kind, t, x, y or theta; a frame id that appears twice; no records).
TruthRecords read_truth(const std::string& path, const std::string& root = "");

}  // namespace tileloc
