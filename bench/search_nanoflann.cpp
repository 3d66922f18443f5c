// nanoflann's KD-tree as the search benchmark's peer: a static tree over the normalised float32
// features of the searchable frames, exact (eps 0) 1-NN with squared L2. With the standard 27
// features the dimension is a template argument (nanoflann then unrolls its distance and keeps
// its per-query vectors on the stack), its best case.
#include "search_peer.h"

#ifdef LMM_HAVE_NANOFLANN
#include <nanoflann.hpp>
#endif

namespace lmm::bench {

#ifdef LMM_HAVE_NANOFLANN
namespace {

struct Points {
  const float* data;
  std::size_t n;
  std::uint32_t dims;
  std::size_t kdtree_get_point_count() const { return n; }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return data[i * dims + d]; }
  template <class Box>
  bool kdtree_get_bbox(Box&) const {
    return false;
  }
};

template <int DIM>
class NanoflannPeer final : public KdTreePeer {
 public:
  using Tree =
      nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Points>, Points, DIM, std::uint32_t>;
  NanoflannPeer(const float* points, std::size_t n, std::uint32_t dims, std::size_t leaf)
      : points_{points, n, dims}, tree_(dims, points_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf)) {
    tree_.buildIndex();
  }
  std::uint32_t nearest(const float* query, float* dist) const override {
    std::uint32_t index = 0;
    tree_.knnSearch(query, 1, &index, dist);
    return index;
  }

 private:
  Points points_;
  Tree tree_;
};

}  // namespace

std::unique_ptr<KdTreePeer> make_nanoflann(const float* points, std::size_t n, std::uint32_t dims,
                                           std::size_t leaf_size) {
  if (dims == 27) return std::make_unique<NanoflannPeer<27>>(points, n, dims, leaf_size);
  return std::make_unique<NanoflannPeer<-1>>(points, n, dims, leaf_size);
}
#else
std::unique_ptr<KdTreePeer> make_nanoflann(const float*, std::size_t, std::uint32_t, std::size_t) { return nullptr; }
#endif

}  // namespace lmm::bench
