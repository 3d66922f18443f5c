// The search benchmark's KD-tree peer (search_nanoflann.cpp, built with -O3 -march=native when
// nanoflann is found): exact 1-nearest neighbour, squared L2, over the given points.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

namespace lmm::bench {

class KdTreePeer {
 public:
  virtual ~KdTreePeer() = default;
  // The index (into the points given) of the nearest point to `query`, its squared distance in *dist.
  virtual std::uint32_t nearest(const float* query, float* dist) const = 0;
};

// nullptr when the build has no nanoflann. `points` (n x dims, row-major) must outlive the tree.
std::unique_ptr<KdTreePeer> make_nanoflann(const float* points, std::size_t n, std::uint32_t dims,
                                           std::size_t leaf_size);

}  // namespace lmm::bench
