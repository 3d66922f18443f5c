// lmm eval MODEL IN.f32 OUT.f32 [--role R]: one network of a model applied to rows of raw float32,
// so that tests (and anyone checking an imported or exported network) can compare the runtime's
// arithmetic with an independent evaluation without writing C++.
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "commands.h"
#include "lmm/lmm.h"

namespace lmm::tools {
namespace {

constexpr const char* kUsage =
    "usage: lmm eval MODEL IN.f32 OUT.f32 [--role decompressor|compressor|stepper|projector]\n";

bool parse_role(const std::string& s, NetworkRole* role) {
  for (NetworkRole r :
       {NetworkRole::Decompressor, NetworkRole::Compressor, NetworkRole::Stepper, NetworkRole::Projector}) {
    if (s == network_role_name(r)) {
      *role = r;
      return true;
    }
  }
  return false;
}

// The same file under another name (a symlink, a hard link, "./x") counts as the same: writing
// OUT must never replace an input.
bool same_file(const std::string& a, const std::string& b) {
  if (a == b) return true;
  struct stat sa, sb;
  return ::stat(a.c_str(), &sa) == 0 && ::stat(b.c_str(), &sb) == 0 && sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}

bool little_endian() {
  const std::uint32_t one = 1;
  std::uint8_t b;
  std::memcpy(&b, &one, 1);
  return b == 1;
}

void byte_swap(std::vector<float>* v) {
  for (float& f : *v) {
    std::uint8_t b[4];
    std::memcpy(b, &f, 4);
    const std::uint8_t r[4] = {b[3], b[2], b[1], b[0]};
    std::memcpy(&f, r, 4);
  }
}

}  // namespace

int command_eval(const std::vector<std::string>& args) {
  if (wants_help(args)) {
    std::printf(
        "%s\n"
        "Evaluates one network of MODEL with the runtime on every row of IN.f32 (raw\n"
        "little-endian float32, rows of the network's input size, in the network's own units) and\n"
        "writes the outputs to OUT.f32 (rows of the output size), through a temporary file renamed\n"
        "into place. OUT may not be MODEL or IN.\n\n"
        "  --role R   the network: decompressor, compressor, stepper or projector\n"
        "             (default decompressor)\n",
        kUsage);
    return 0;
  }
  std::vector<std::string> files;
  NetworkRole role = NetworkRole::Decompressor;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--role") {
      if (i + 1 >= args.size() || !parse_role(args[i + 1], &role)) {
        std::fprintf(stderr, "lmm eval: --role needs decompressor, compressor, stepper or projector, got '%s'\n",
                     i + 1 < args.size() ? args[i + 1].c_str() : "");
        return 2;
      }
      ++i;
    } else if (args[i].rfind("--", 0) == 0) {
      std::fprintf(stderr, "lmm eval: unknown option '%s'\n", args[i].c_str());
      return 2;
    } else {
      files.push_back(args[i]);
    }
  }
  if (files.size() != 3) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  const std::string &model_path = files[0], &in = files[1], &out = files[2];
  if (same_file(out, model_path) || same_file(out, in)) {
    std::fprintf(stderr, "lmm eval: %s is an input (MODEL or IN); refusing to overwrite it\n", out.c_str());
    return 2;
  }
  std::optional<Model> model = load_model("eval", model_path);
  if (!model) return 1;
  const NetworkInfo* net = model->network(role);
  if (!net) {
    std::fprintf(stderr, "lmm eval: %s has no %s\n", model_path.c_str(), network_role_name(role));
    return 1;
  }
  const std::size_t ni = net->inputs(), no = net->outputs();
  std::vector<std::uint8_t> bytes;
  if (!read_file(in, &bytes)) {
    std::fprintf(stderr, "lmm eval: %s: cannot read\n", in.c_str());
    return 1;
  }
  if (ni == 0 || bytes.size() % (ni * 4) != 0) {
    std::fprintf(stderr, "lmm eval: %s: %zu bytes is not a whole number of rows of %zu float32 (the %s's input size)\n",
                 in.c_str(), bytes.size(), ni, network_role_name(role));
    return 1;
  }
  const std::size_t rows = bytes.size() / (ni * 4);
  std::vector<float> input(rows * ni), output(rows * no);
  if (!input.empty()) std::memcpy(input.data(), bytes.data(), bytes.size());
  // The file is little-endian whatever the machine (the cross-compiled targets include none that
  // is not, but a silent misreading would be the worst failure).
  const bool swap = !little_endian();
  if (swap) byte_swap(&input);

  // evaluate_network takes one row at a time.
  Workspace ws(*model);
  for (std::size_t r = 0; r < rows; ++r) {
    const Status st = evaluate_network(*model, role, Span<const float>(input.data() + r * ni, ni), ws,
                                       Span<float>(output.data() + r * no, no));
    if (!st) {
      std::fprintf(stderr, "lmm eval: %s: row %zu: %s\n", in.c_str(), r, st.message().c_str());
      return 1;
    }
  }
  if (swap) byte_swap(&output);

  // A temporary beside OUT, renamed into place: a failed or interrupted run leaves no half file.
  const std::string tmp = out + ".tmp" + std::to_string(static_cast<long>(::getpid()));
  std::FILE* f = std::fopen(tmp.c_str(), "wbx");
  if (!f) {
    std::fprintf(stderr, "lmm eval: cannot write %s: %s\n", tmp.c_str(), std::strerror(errno));
    return 1;
  }
  const bool written = std::fwrite(output.data(), sizeof(float), output.size(), f) == output.size();
  if (std::fclose(f) != 0 || !written || std::rename(tmp.c_str(), out.c_str()) != 0) {
    std::fprintf(stderr, "lmm eval: write error on %s: %s\n", out.c_str(), std::strerror(errno));
    std::remove(tmp.c_str());
    return 1;
  }
  std::fprintf(stderr, "eval: %zu rows -> %s\n", rows, out.c_str());
  return 0;
}

}  // namespace lmm::tools
