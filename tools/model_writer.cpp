#include "model_writer.h"

#include "files.h"

#include <cstdio>
#include <string>

#include "lmm_generated.h"
#include "lmm_layouts.h"

namespace lmm::tools {
namespace {

template <class T>
flatbuffers::Offset<flatbuffers::Vector<T>> aligned(flatbuffers::FlatBufferBuilder& b, const std::vector<T>& v) {
  b.ForceVectorAlignment(v.size(), sizeof(T), 64);
  return b.CreateVector(v);
}

flatbuffers::Offset<fb::Tensor> tensor(flatbuffers::FlatBufferBuilder& b, const TensorSpec& t) {
  flatbuffers::Offset<flatbuffers::Vector<float>> f32, scales, offsets;
  flatbuffers::Offset<flatbuffers::Vector<std::uint16_t>> f16;
  flatbuffers::Offset<flatbuffers::Vector<std::int8_t>> i8;
  if (!t.f32.empty() || t.dtype == SpecDType::F32) f32 = aligned(b, t.f32);
  if (!t.f16.empty()) f16 = aligned(b, t.f16);
  if (!t.i8.empty() || t.dtype == SpecDType::I8 || t.dtype == SpecDType::I4) i8 = aligned(b, t.i8);
  if (!t.scales.empty()) scales = aligned(b, t.scales);
  if (!t.offsets.empty()) offsets = aligned(b, t.offsets);
  return fb::CreateTensor(b, static_cast<fb::DType>(t.dtype), t.rows, t.cols, f32, f16, i8,
                          t.scales_per_row ? fb::ScaleAxis_Row : fb::ScaleAxis_Column, scales, offsets);
}

flatbuffers::Offset<fb::Layout> layout(flatbuffers::FlatBufferBuilder& b, std::uint32_t size,
                                       const std::vector<SegmentSpec>& segments) {
  std::vector<flatbuffers::Offset<fb::Segment>> segs;
  segs.reserve(segments.size());
  for (const SegmentSpec& s : segments) segs.push_back(fb::CreateSegment(b, b.CreateString(s.name), s.offset, s.size));
  return fb::CreateLayout(b, size, b.CreateVector(segs));
}

}  // namespace

std::vector<std::uint8_t> serialize(const ModelSpec& spec) {
  flatbuffers::FlatBufferBuilder b(1 << 16);
  std::vector<flatbuffers::Offset<fb::Network>> nets;
  for (const NetworkSpec& n : spec.networks) {
    std::vector<flatbuffers::Offset<fb::Dense>> layers;
    for (const LayerSpec& l : n.layers) {
      auto w = tensor(b, l.weight);
      auto bias = aligned(b, l.bias);
      flatbuffers::Offset<fb::ActivationQuant> quant;
      if (l.quantised_input)
        quant = fb::CreateActivationQuant(b, l.input_scale, l.input_qmin, l.input_qmax, b.CreateString("test"));
      layers.push_back(
          fb::CreateDense(b, l.inputs, l.outputs, static_cast<fb::Activation>(l.activation), w, bias, quant));
    }
    auto lv = b.CreateVector(layers);
    auto im = aligned(b, n.input_mean), is = aligned(b, n.input_std);
    auto om = aligned(b, n.output_mean), os = aligned(b, n.output_std);
    nets.push_back(fb::CreateNetwork(b, static_cast<fb::Role>(n.role), lv, im, is, om, os));
  }
  auto nets_vec = b.CreateVector(nets);

  flatbuffers::Offset<fb::Database> db;
  if (spec.has_database) {
    std::vector<flatbuffers::Offset<fb::Clip>> clips;
    for (const ClipSpec& c : spec.clips) clips.push_back(fb::CreateClip(b, b.CreateString(c.name), c.start, c.end));
    auto cv = b.CreateVector(clips);
    flatbuffers::Offset<fb::Tensor> x, z, y;
    if (spec.db_x) x = tensor(b, *spec.db_x);
    if (spec.db_z) z = tensor(b, *spec.db_z);
    if (spec.db_y) y = tensor(b, *spec.db_y);
    db = fb::CreateDatabase(b, spec.frames, cv, x, z, y);
  }

  std::vector<flatbuffers::Offset<flatbuffers::String>> names;
  for (const std::string& n : spec.names) names.push_back(b.CreateString(n));
  auto names_vec = b.CreateVector(names);
  auto parents = b.CreateVector(spec.parents);
  auto offsets = aligned(b, spec.offsets);
  auto skeleton = fb::CreateSkeleton(b, names_vec, parents, offsets, spec.fps, spec.source_fps, spec.hips,
                                     spec.left_foot, spec.right_foot, spec.left_toe, spec.right_toe);
  auto xl = layout(b, spec.x_size, spec.x_segments);
  auto yl = layout(b, spec.y_size, spec.y_segments);
  std::vector<flatbuffers::Offset<fb::KeyValue>> meta;
  for (const auto& [k, v] : spec.metadata) meta.push_back(fb::CreateKeyValue(b, b.CreateString(k), b.CreateString(v)));
  auto meta_vec = b.CreateVector(meta);
  auto producer = b.CreateString(spec.producer);
  auto root = fb::CreateModel(b, spec.format_version, producer, meta_vec, skeleton, xl, yl, spec.z_size, nets_vec, db);
  b.FinishSizePrefixed(root, spec.identifier.c_str());
  return std::vector<std::uint8_t>(b.GetBufferPointer(), b.GetBufferPointer() + b.GetSize());
}

Status write_model_file(const std::string& path, const ModelSpec& spec) {
  const std::vector<std::uint8_t> bytes = serialize(spec);
  return write_file_atomically(path, [&](std::FILE* f) {
    return std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size()
               ? Status::success()
               : Status(ErrorCode::IoError, path + ": write failed");
  });
}

namespace {

// Lays the rules out in order: offsets follow from the sizes, per-joint rules count joints 1..J-1.
template <std::size_t N>
std::vector<SegmentSpec> lay_out(const layouts::SegmentRule (&rules)[N], std::uint32_t stored_joints,
                                 std::uint32_t* size) {
  std::vector<SegmentSpec> out;
  std::uint32_t offset = 0;
  for (const layouts::SegmentRule& r : rules) {
    const std::uint32_t n = r.size + r.per_joint * stored_joints;
    out.push_back(SegmentSpec{r.name, offset, n});
    offset += n;
  }
  *size = offset;
  return out;
}

}  // namespace

std::vector<SegmentSpec> feature_segments(std::uint32_t* size) { return lay_out(layouts::kFeature, 0, size); }

std::vector<SegmentSpec> pose_segments(std::uint32_t joints, std::uint32_t* size) {
  return lay_out(layouts::kPose, joints - 1, size);
}

}  // namespace lmm::tools
