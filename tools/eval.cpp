// lmm eval MODEL IN.f32 OUT.f32 [--role R]: one network of a model applied to rows of raw float32,
// so that tests (and anyone checking an imported or exported network) can compare the runtime's
// arithmetic with an independent evaluation without writing C++.
#include <sys/stat.h>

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

struct Options {
  std::string model, in, out;
  NetworkRole role = NetworkRole::Decompressor;
};

// 0 when the arguments make Options, else the exit code (2: bad usage).
int parse(const std::vector<std::string>& args, Options* o) {
  std::vector<std::string> files;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--role") {
      if (i + 1 >= args.size() || !parse_network_role(args[i + 1], &o->role)) {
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
  o->model = files[0];
  o->in = files[1];
  o->out = files[2];
  if (same_file(o->out, o->model) || same_file(o->out, o->in)) {
    std::fprintf(stderr, "lmm eval: %s is an input (MODEL or IN); refusing to overwrite it\n", o->out.c_str());
    return 2;
  }
  return 0;
}

// IN's rows of `inputs` float32 (little-endian whatever the machine: the cross-compiled targets
// include none that is not, but a silent misreading would be the worst failure); empty string
// when they read, else what is wrong.
std::string read_rows(const Options& o, std::size_t inputs, std::vector<float>* rows) {
  std::vector<std::uint8_t> bytes;
  if (!read_file(o.in, &bytes)) return o.in + ": cannot read";
  if (inputs == 0 || bytes.size() % (inputs * sizeof(float)) != 0)
    return o.in + ": " + std::to_string(bytes.size()) + " bytes is not a whole number of rows of " +
           std::to_string(inputs) + " float32 (the " + network_role_name(o.role) + "'s input size)";
  rows->resize(bytes.size() / sizeof(float));
  if (!rows->empty()) std::memcpy(rows->data(), bytes.data(), bytes.size());
  if (!little_endian()) byte_swap(rows);
  return {};
}

// The network on every row (evaluate_network takes one row at a time).
Status evaluate_rows(const Model& model, NetworkRole role, const std::vector<float>& input, std::size_t ni,
                     std::size_t no, std::vector<float>* output) {
  const std::size_t rows = input.size() / ni;
  output->assign(rows * no, 0.0f);
  Workspace ws(model);
  for (std::size_t r = 0; r < rows; ++r) {
    const Status st = evaluate_network(model, role, Span<const float>(input.data() + r * ni, ni), ws,
                                       Span<float>(output->data() + r * no, no));
    if (!st) return Status(st.code(), "row " + std::to_string(r) + ": " + st.message());
  }
  if (!little_endian()) byte_swap(output);
  return Status::success();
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
  Options o;
  if (const int code = parse(args, &o)) return code;
  std::optional<Model> model = load_model("eval", o.model);
  if (!model) return 1;
  const NetworkInfo* net = model->network(o.role);
  if (!net) {
    std::fprintf(stderr, "lmm eval: %s has no %s\n", o.model.c_str(), network_role_name(o.role));
    return 1;
  }
  std::vector<float> input, output;
  if (const std::string problem = read_rows(o, net->inputs(), &input); !problem.empty()) {
    std::fprintf(stderr, "lmm eval: %s\n", problem.c_str());
    return 1;
  }
  if (const Status st = evaluate_rows(*model, o.role, input, net->inputs(), net->outputs(), &output); !st) {
    std::fprintf(stderr, "lmm eval: %s: %s\n", o.in.c_str(), st.message().c_str());
    return 1;
  }
  const Status st = write_file_atomically(o.out, [&](std::FILE* f) {
    return std::fwrite(output.data(), sizeof(float), output.size(), f) == output.size()
               ? Status::success()
               : Status(ErrorCode::IoError, "write error on " + o.out);
  });
  if (!st) {
    std::fprintf(stderr, "lmm eval: %s\n", st.message().c_str());
    return 1;
  }
  std::fprintf(stderr, "eval: %zu rows -> %s\n", input.size() / net->inputs(), o.out.c_str());
  return 0;
}

}  // namespace lmm::tools
