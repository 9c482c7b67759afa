#include "tileloc/fuse/fused_bag.hpp"

namespace tileloc {

FusedBagOutput::FusedBagOutput(const FusedBagOptions& o)
    : writer_(o.path, o.topic, o.frame_id, o.child_frame_id) {}

void FusedBagOutput::write(const FusedState& s) {
  BagPose p;
  p.stamp = s.t;
  p.x = s.pose.x;
  p.y = s.pose.y;
  p.yaw = s.pose.theta;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) p.cov[3 * i + j] = s.cov(i, j);
  writer_.write(p);
}

void FusedBagOutput::commit() { writer_.commit(); }

}  // namespace tileloc
