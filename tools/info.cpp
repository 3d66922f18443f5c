// lmm info / lmm verify, and the helpers every command shares (commands.h)
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "commands.h"
#include "json.h"
#include "lmm/lmm.h"

namespace lmm::tools {

bool wants_help(const std::vector<std::string>& args) {
  for (const std::string& a : args)
    if (a == "--help" || a == "-h") return true;
  return false;
}

bool parse_network_role(const std::string& name, NetworkRole* role) {
  for (int r = 0; r < kNetworkRoleCount; ++r) {
    if (name == network_role_name(static_cast<NetworkRole>(r))) {
      *role = static_cast<NetworkRole>(r);
      return true;
    }
  }
  return false;
}

std::optional<Model> load_model(const char* command, const std::string& path) {
  auto model = Model::load_file(path);
  if (!model) {
    std::fprintf(stderr, "lmm %s: %s\n", command, model.status().message().c_str());
    return std::nullopt;
  }
  return std::optional<Model>(std::move(model).value());
}

namespace {

void print_tensor(Json& j, const char* key, const TensorInfo& t) {
  j.begin_object(key).value("present", t.present);
  if (t.present)
    j.value("dtype", dtype_name(t.dtype)).value("rows", t.rows).value("cols", t.cols).value("bytes", t.bytes);
  j.end_object();
}

std::string info_json(const Model& m) {
  Json j;
  j.begin_object();
  j.value("format_version", m.format_version()).value("producer", m.producer()).value("file_bytes", m.file_bytes());
  j.value("kernel_path", kernel_path_name(m.kernel_path()));
  j.begin_array("available_kernel_paths");
  for (KernelPath p : available_kernel_paths()) j.value(nullptr, kernel_path_name(p));
  j.end_array();
  const Skeleton& s = m.skeleton();
  j.begin_object("skeleton")
      .value("joints", s.joint_count())
      .value("fps", double(s.fps))
      .value("source_fps", double(s.source_fps));
  j.begin_array("names");
  for (const std::string& n : s.names) j.value(nullptr, n);
  j.end_array().end_object();
  j.value("feature_size", m.feature_size()).value("pose_size", m.pose_size()).value("latent_size", m.latent_size());
  std::size_t total = 0;
  j.begin_array("networks");
  for (const NetworkInfo& n : m.networks()) {
    j.begin_object().value("role", network_role_name(n.role)).value("inputs", n.inputs()).value("outputs", n.outputs());
    j.value("parameter_bytes", n.parameter_bytes).value("multiply_adds", n.multiply_adds());
    j.begin_array("layers");
    for (const LayerInfo& l : n.layers) {
      j.begin_object()
          .value("inputs", l.inputs)
          .value("outputs", l.outputs)
          .value("activation", activation_name(l.activation));
      j.value("dtype", dtype_name(l.dtype)).value("parameter_bytes", l.parameter_bytes);
      if (l.quantised_input)
        j.value("input_scale", double(l.input_scale))
            .value("input_qmin", l.input_qmin)
            .value("input_qmax", l.input_qmax);
      j.end_object();
    }
    j.end_array().end_object();
    total += n.parameter_bytes;
  }
  j.end_array();
  j.value("parameter_bytes", total);
  j.value("basic_motion_matching", bool(check_character_model(m, CharacterMode::Basic)));
  j.value("learned_motion_matching", bool(check_character_model(m, CharacterMode::Learned)));
  const DatabaseInfo& d = m.database();
  j.begin_object("database").value("present", d.present);
  if (d.present) {
    j.value("frames", d.frames).value("clips", d.clips.size());
    print_tensor(j, "x", d.x);
    print_tensor(j, "z", d.z);
    print_tensor(j, "y", d.y);
    const LatentKeysInfo& k = d.z_keys;
    j.begin_object("z_keys").value("present", k.present);
    if (k.present) {
      j.value("stride", k.stride).value("interpolation", interpolation_name(k.interpolation)).value("keys", k.keys);
      j.value("bits_per_key", k.bits_per_key).value("bytes", k.bytes);
    }
    j.end_object();
    const CorrectionsInfo& c = d.y_corrections;
    j.begin_object("y_corrections").value("present", c.present).value("frames", c.frames);
    j.value("entries", c.entries).value("bytes", c.bytes);
    j.end_object();
    j.value("bytes", d.x.bytes + d.z.bytes + d.y.bytes + k.bytes + c.bytes);
  }
  j.end_object();
  j.begin_array("metadata");
  for (const auto& [k, v] : m.metadata()) j.begin_object().value("key", k).value("value", v).end_object();
  j.end_array();
  j.end_object();
  return j.str();
}

void print_info_text(const Model& m) {
  std::printf("format version %u, %zu bytes, producer: %s\n", m.format_version(), m.file_bytes(), m.producer().c_str());
  std::printf("kernel path: %s (available:", kernel_path_name(m.kernel_path()));
  for (KernelPath p : available_kernel_paths()) std::printf(" %s", kernel_path_name(p));
  std::printf(")\n");
  const Skeleton& s = m.skeleton();
  std::printf("skeleton: %zu joints, %.3g fps (captured at %.3g)\n", s.joint_count(), double(s.fps),
              double(s.source_fps));
  std::printf("vectors: x %u, y %u, z %u\n", m.feature_size(), m.pose_size(), m.latent_size());
  std::size_t total = 0;
  for (const NetworkInfo& n : m.networks()) {
    std::printf("%s: %u -> %u, %zu parameter bytes, %zu multiply-adds\n", network_role_name(n.role), n.inputs(),
                n.outputs(), n.parameter_bytes, n.multiply_adds());
    for (std::size_t i = 0; i < n.layers.size(); ++i) {
      const LayerInfo& l = n.layers[i];
      std::printf("  layer %zu: %u -> %u %s, %s weights, %zu bytes\n", i + 1, l.inputs, l.outputs,
                  activation_name(l.activation), dtype_name(l.dtype), l.parameter_bytes);
    }
    total += n.parameter_bytes;
  }
  std::printf("parameters: %zu bytes\n", total);
  for (CharacterMode mode : {CharacterMode::Basic, CharacterMode::Learned}) {
    const Status st = check_character_model(m, mode);
    std::printf("%s motion matching: %s\n", character_mode_name(mode), st ? "yes" : ("no: " + st.message()).c_str());
  }
  const DatabaseInfo& d = m.database();
  if (!d.present) {
    std::printf("database: none\n");
    return;
  }
  std::printf("database: %u frames in %zu clips\n", d.frames, d.clips.size());
  const std::pair<const char*, const TensorInfo*> tensors[] = {{"x", &d.x}, {"z", &d.z}, {"y", &d.y}};
  for (const auto& [name, t] : tensors)
    if (t->present)
      std::printf("  %s: %u x %u %s, %zu bytes\n", name, t->rows, t->cols, dtype_name(t->dtype), t->bytes);
  const LatentKeysInfo& k = d.z_keys;
  if (k.present)
    std::printf("  z: %u keys (%s), %s, %u bits per key, %zu bytes\n", k.keys,
                k.stride ? ("every " + std::to_string(k.stride) + " frames").c_str() : "placed by a mask",
                interpolation_name(k.interpolation), k.bits_per_key, k.bytes);
  if (d.y_corrections.present)
    std::printf("  y corrections: %u frames (%u entries), %zu bytes\n", d.y_corrections.frames, d.y_corrections.entries,
                d.y_corrections.bytes);
}

}  // namespace

int command_info(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "usage: lmm info FILE [--json]\n\nDescribes a model file: networks, layers, dtypes, parameter bytes,\n"
        "database frames and bytes, and the kernel path this machine uses.\n");
    return 0;
  }
  std::string path;
  bool json = false;
  for (const std::string& a : args) {
    if (a == "--json") {
      json = true;
    } else if (path.empty() && a.rfind("--", 0) != 0) {
      path = a;
    } else {
      std::fprintf(stderr, "lmm info: unexpected argument '%s'\n", a.c_str());
      return 2;
    }
  }
  if (path.empty()) {
    std::fprintf(stderr, "usage: lmm info FILE [--json]\n");
    return 2;
  }
  const std::optional<Model> model = load_model("info", path);
  if (!model) return 1;
  if (json) {
    std::printf("%s\n", info_json(*model).c_str());
  } else {
    print_info_text(*model);
  }
  return 0;
}

int command_verify(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "usage: lmm verify FILE\n\nExit status 0 when FILE is a valid lmm model; otherwise 1 and the reason.\n");
    return 0;
  }
  if (args.size() != 1) {
    std::fprintf(stderr, "usage: lmm verify FILE\n");
    return 2;
  }
  auto model = Model::load_file(args[0]);
  if (!model) {
    std::fprintf(stderr, "invalid: %s (%s)\n", model.status().message().c_str(),
                 error_code_name(model.status().code()));
    return 1;
  }
  std::printf("ok: %s\n", args[0].c_str());
  return 0;
}

}  // namespace lmm::tools
