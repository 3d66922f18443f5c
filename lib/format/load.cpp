// Loading: read the bytes, check the envelope (size prefix, identifier, version), run the
// FlatBuffers verifier, then the semantic checks, then repack the networks for the kernels.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <limits>
#include <new>
#include <sstream>

#include "format/model_access.h"
#include "util/exceptions.h"
#include "util/file.h"

namespace lmm {
namespace {

template <class... Parts>
Status error(ErrorCode code, const std::string& name, const Parts&... parts) {
  std::ostringstream s;
  s << name << ": ";
  (s << ... << parts);
  return Status(code, s.str());
}

std::uint32_t read_u32(const std::uint8_t* p) noexcept {
  return std::uint32_t(p[0]) | std::uint32_t(p[1]) << 8 | std::uint32_t(p[2]) << 16 | std::uint32_t(p[3]) << 24;
}

Result<Model> finish_load(std::unique_ptr<Model::Impl> impl, const LoadOptions& options) {
  const std::string& name = impl->name;
  if (impl->data == nullptr) {  // the model's own copy
    impl->data = impl->bytes.data();
    impl->size = impl->bytes.size();
  }
  const std::uint8_t* data = impl->data;
  const std::size_t size = impl->size;
  if (size == 0) return error(ErrorCode::Truncated, name, "the file is empty");
  if (size < 12) return error(ErrorCode::Truncated, name, "only ", size, " bytes, too short for an lmm model");
  if (std::memcmp(data + 8, fb::ModelIdentifier(), 4) != 0) {
    return error(ErrorCode::WrongIdentifier, name, "not an lmm model (file identifier is not '", fb::ModelIdentifier(),
                 "')");
  }
  const std::uint64_t declared = std::uint64_t(read_u32(data)) + 4;
  if (declared > size)
    return error(ErrorCode::Truncated, name, "truncated: the header declares ", declared, " bytes, the file has ",
                 size);
  if (declared < size)
    return error(ErrorCode::CorruptFile, name, size - declared, " unexpected bytes after the ", declared,
                 " bytes the header declares");
  flatbuffers::Verifier verifier(data, size);
  if (!fb::VerifySizePrefixedModelBuffer(verifier))
    return error(ErrorCode::CorruptFile, name, "corrupt: the FlatBuffers verifier rejected the file");
  impl->root = fb::GetSizePrefixedModel(data);
  const std::uint32_t version = impl->root->format_version();
  if (version == 0) return error(ErrorCode::CorruptFile, name, "format_version is missing");
  if (version > kFormatVersion)
    return error(ErrorCode::UnsupportedVersion, name, "format version ", version, " is newer than this runtime reads (",
                 kFormatVersion, "): update lmm");

  KernelPath path = options.kernel_path == KernelPath::Auto ? default_kernel_path() : options.kernel_path;
  if (!kernel_path_available(path))
    return error(ErrorCode::Unsupported, name, "kernel path '", kernel_path_name(path),
                 "' is not available in this build on this CPU");
  impl->path = path;
  impl->kernels = detail::kernel_set(path);

  Status st = detail::validate_model(*impl);
  if (!st) return Status(st.code(), name + ": " + st.message());
  st = detail::pack_networks(*impl, options);
  if (!st) return Status(st.code(), name + ": " + st.message());
  return detail::ModelAccess::make(std::move(impl));
}

}  // namespace

Result<Model> Model::load_memory(Span<const std::uint8_t> bytes, const LoadOptions& options, const std::string& name) {
  LMM_TRY {
    auto impl = std::make_unique<Impl>();
    impl->name = name;
    impl->bytes.assign(bytes.begin(), bytes.end());
    return finish_load(std::move(impl), options);
  }
  LMM_CATCH_BAD_ALLOC(return error(ErrorCode::IoError, name, "out of memory while loading");)
}

Result<Model> Model::load_borrowed(Span<const std::uint8_t> bytes, const LoadOptions& options,
                                   const std::string& name) {
  if (reinterpret_cast<std::uintptr_t>(bytes.data()) % detail::kAlignment != 0)
    return error(ErrorCode::InvalidArgument, name, "a borrowed buffer must start on a ", detail::kAlignment,
                 "-byte boundary (this one is at address ", static_cast<const void*>(bytes.data()),
                 "): align it or use load_memory, which copies");
  LMM_TRY {
    auto impl = std::make_unique<Impl>();
    impl->name = name;
    impl->data = bytes.data();
    impl->size = bytes.size();
    return finish_load(std::move(impl), options);
  }
  LMM_CATCH_BAD_ALLOC(return error(ErrorCode::IoError, name, "out of memory while loading");)
}

Result<Model> Model::load_file(const std::string& path, const LoadOptions& options) {
  LMM_TRY {
    const detail::FileStatus info = detail::file_status(path);
    if (info.error != 0) return error(ErrorCode::IoError, path, "cannot open: ", std::strerror(info.error));
    if (info.directory) return error(ErrorCode::IoError, path, "is a directory, not a model file");
    // A FIFO or a device would block the read or never end it.
    if (!info.regular) return error(ErrorCode::IoError, path, "is not a regular file");
    // A size a 32-bit address space cannot hold is refused, not cut to its low bits.
    if (info.bytes > std::numeric_limits<std::size_t>::max())
      return error(ErrorCode::IoError, path, "is too large to load (", info.bytes, " bytes)");
    std::FILE* f = detail::open_file(path, "rb");
    if (!f) return error(ErrorCode::IoError, path, "cannot open: ", std::strerror(errno));
    auto impl = std::make_unique<Impl>();
    impl->name = path;
    if (info.bytes > 0) impl->bytes.resize(static_cast<std::size_t>(info.bytes));
    const std::size_t got = impl->bytes.empty() ? 0 : std::fread(impl->bytes.data(), 1, impl->bytes.size(), f);
    const bool read_error = std::ferror(f) != 0;
    std::fclose(f);
    if (read_error) return error(ErrorCode::IoError, path, "read error: ", std::strerror(errno));
    impl->bytes.resize(got);
    return finish_load(std::move(impl), options);
  }
  LMM_CATCH_BAD_ALLOC(return error(ErrorCode::IoError, path, "out of memory while loading");)
}

Model::Model() noexcept = default;
Model::Model(std::unique_ptr<Impl> impl) noexcept : impl_(std::move(impl)) {}
Model::Model(Model&&) noexcept = default;
Model& Model::operator=(Model&&) noexcept = default;
Model::~Model() = default;

const Model::Impl& Model::impl() const noexcept {
  static const Impl empty_model = [] {
    Impl impl;
    impl.name = "<empty model>";
    return impl;
  }();
  return impl_ ? *impl_ : empty_model;
}

std::uint32_t Model::format_version() const noexcept { return impl_ ? impl_->root->format_version() : 0; }
const std::string& Model::producer() const noexcept { return impl().producer; }
const std::vector<std::pair<std::string, std::string>>& Model::metadata() const noexcept { return impl().metadata; }
const Skeleton& Model::skeleton() const noexcept { return impl().skeleton; }
const Layout& Model::x_layout() const noexcept { return impl().x_layout; }
const Layout& Model::y_layout() const noexcept { return impl().y_layout; }
std::uint32_t Model::latent_size() const noexcept { return impl().z_size; }
const std::vector<NetworkInfo>& Model::networks() const noexcept { return impl().networks; }
const DatabaseInfo& Model::database() const noexcept { return impl().database; }
KernelPath Model::kernel_path() const noexcept { return impl().path; }
std::size_t Model::file_bytes() const noexcept { return impl().size; }

const NetworkInfo* Model::network(NetworkRole role) const noexcept {
  for (const NetworkInfo& n : impl().networks)
    if (n.role == role) return &n;
  return nullptr;
}

std::size_t Model::packed_bytes() const noexcept {
  std::size_t bytes = 0;
  for (const auto& p : impl().packed)
    if (p) bytes += p->bytes();
  return bytes;
}

std::size_t NetworkInfo::multiply_adds() const noexcept {
  std::size_t n = 0;
  for (const LayerInfo& l : layers) n += std::size_t(l.inputs) * l.outputs;
  return n;
}

const Segment* Layout::find(std::string_view name) const noexcept {
  for (const Segment& s : segments)
    if (s.name == name) return &s;
  return nullptr;
}

const char* interpolation_name(Interpolation interpolation) noexcept {
  switch (interpolation) {
    case Interpolation::Linear: return "linear";
    case Interpolation::Hermite: return "hermite";
  }
  return "unknown";
}

std::string Status::to_string() const {
  if (ok()) return "ok";
  return std::string(error_code_name(code_)) + ": " + message_;
}

}  // namespace lmm
