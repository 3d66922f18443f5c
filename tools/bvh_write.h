// The project's one BVH writer (the trainer reads BVH; the tools write it): a skeleton's
// hierarchy, then one line per pose, in centimetres with Z Y X rotation channels. Joints 0 (the
// simulation bone) and 1 (the hips) carry positions; the others rotations only.
#pragma once

#include <cstddef>
#include <cstdio>
#include <vector>

#include "lmm/model.h"
#include "lmm/pose.h"

namespace lmm::tools {

class BvhWriter {
 public:
  // Writes the HIERARCHY and the MOTION header for `frames` frames at the skeleton's rate.
  BvhWriter(std::FILE* f, const Skeleton& skeleton, std::size_t frames);
  // One frame: the pose's local transforms (joint 0 is the root, placed in the world).
  void frame(const Pose& pose) const;

 private:
  std::FILE* f_;
  std::vector<std::size_t> order_;  // the joints depth first, as the hierarchy lists them
};

}  // namespace lmm::tools
