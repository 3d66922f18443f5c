// The test firmware: every golden case (tests/micro/CMakeLists.txt embeds the trainer-written
// models, inputs and outputs in flash) through lmm_micro on both kernels, compared with the
// expected outputs (int8 cases bit for bit, float ones within the host tests' tolerance), then
// the time per pose of the int8 decompressor. Prints one line per case and
// "lmm micro: PASS" or "lmm micro: FAIL"; the exit status says the same.
#include <cmath>
#include <cstdint>
#include <cstring>

#include "golden_cases.h"
#include "lmm/micro.h"
#include "semihost.h"
#include "timer.h"

namespace {

using lmm::NetworkRole;
namespace micro = lmm::micro;

// Room for the widest golden network's workspace and outputs (checked: a case that needs more
// fails by name instead of overrunning).
constexpr std::size_t kWorkspaceFloats = 8192;
constexpr std::size_t kMaxOutputs = 1024;
float g_workspace[kWorkspaceFloats];
float g_output[kMaxOutputs];
// Room for the joint transforms of decode_pose (the golden skeletons have 23).
constexpr std::size_t kMaxJoints = 128;
micro::Transform g_joints[kMaxJoints];

bool role_named(const char* name, NetworkRole* out) {
  for (int r = 0; r < lmm::kNetworkRoleCount; ++r) {
    if (std::strcmp(lmm::network_role_name(static_cast<NetworkRole>(r)), name) == 0) {
      *out = static_cast<NetworkRole>(r);
      return true;
    }
  }
  return false;
}

void line(const char* a, const char* b = "", const char* c = "", const char* d = "") {
  lmm_write(a);
  lmm_write(b);
  lmm_write(c);
  lmm_write(d);
}

// Whether `got` matches case `c`'s expected row: bit for bit for int8 models, else within
// 1e-4 relative (PyTorch's outputs: 1e-4 of each output's std), as tests/cpp/test_micro.cpp.
bool row_matches(const GoldenCase& c, const float* got, const float* want) {
  const bool int8 = std::strncmp(c.name, "int8_", 5) == 0;
  if (int8) return std::memcmp(got, want, c.outputs * sizeof(float)) == 0;
  for (std::uint32_t o = 0; o < c.outputs; ++o) {
    const float tolerance = c.ystd ? 1e-4f * c.ystd[o] : 1e-4f * std::fmax(1.0f, std::fabs(want[o]));
    if (!(std::fabs(got[o] - want[o]) <= tolerance)) return false;
  }
  return true;
}

bool run_case(const GoldenCase& c, micro::Kernel kernel) {
  const char* kname = micro::kernel_name(kernel);
  NetworkRole role = NetworkRole::Decompressor;
  if (!role_named(c.role, &role)) {
    line("FAIL ", c.name, ": unknown role ", c.role);
    lmm_write("\n");
    return false;
  }
  micro::Model m;
  const micro::Error e = micro::load(lmm::Span<const std::uint8_t>(c.model, c.model_size), &m, kernel);
  if (!e.ok()) {
    line("FAIL ", c.name, ": ", e.message);
    lmm_write("\n");
    return false;
  }
  if (micro::workspace_floats(m, role) > kWorkspaceFloats || c.outputs > kMaxOutputs) {
    line("FAIL ", c.name, ": needs a larger workspace in tests/micro/main.cpp\n");
    return false;
  }
  const lmm::Span<float> ws(g_workspace, micro::workspace_floats(m, role));
  for (std::uint32_t r = 0; r < c.rows; ++r) {
    const lmm::Span<const float> in(c.in + std::size_t(r) * c.inputs, c.inputs);
    const micro::Error run = micro::evaluate(m, role, in, lmm::Span<float>(g_output, c.outputs), ws);
    if (!run.ok() || !row_matches(c, g_output, c.out + std::size_t(r) * c.outputs)) {
      line("FAIL ", c.name, " on ", kname);
      lmm_write(": row ");
      lmm_write_u32(r);
      line(" ", run.ok() ? "differs" : run.message, "\n");
      return false;
    }
  }
  line("PASS ", c.name, " on ", kname);
  lmm_write(": ");
  lmm_write_u32(c.rows);
  lmm_write(std::strncmp(c.name, "int8_", 5) == 0 ? " rows bit-identical\n" : " rows within tolerance\n");
  return true;
}

// The bytes between two symbols of golden_data.S.
lmm::Span<const std::uint8_t> bytes(const unsigned char* begin, const unsigned char* end) {
  return lmm::Span<const std::uint8_t>(begin, static_cast<std::size_t>(end - begin));
}

// A float array of golden_data.S (64-byte aligned there).
const float* floats(const unsigned char* p) {
  const void* v = p;
  return static_cast<const float*>(v);
}

// decode_pose on the pose_fk case: every frame's global transforms within 2e-5 of the trainer's
// (as tests/cpp/test_golden.cpp holds the full runtime).
bool run_pose_case() {
  micro::Model m;
  const micro::Error e = micro::load(bytes(lmm_pose_fk_lmm, lmm_pose_fk_lmm_end), &m);
  if (!e.ok() || m.joint_count > kMaxJoints) {
    line("FAIL pose_fk: ", e.ok() ? "too many joints for tests/micro/main.cpp" : e.message, "\n");
    return false;
  }
  const std::size_t frames = static_cast<std::size_t>(lmm_pose_fk_y_end - lmm_pose_fk_y) / 4 / m.pose_size;
  const float* y = floats(lmm_pose_fk_y);
  const float* gpos = floats(lmm_pose_fk_gpos);
  const float* grot = floats(lmm_pose_fk_grot);
  for (std::size_t r = 0; r < frames; ++r) {
    const micro::Error d = micro::decode_pose(m, lmm::Span<const float>(y + r * m.pose_size, m.pose_size),
                                              lmm::Span<micro::Transform>(g_joints, m.joint_count));
    bool same = d.ok();
    for (std::size_t j = 0; same && j < m.joint_count; ++j) {
      const float* p = gpos + (r * m.joint_count + j) * 3;
      const float* g = grot + (r * m.joint_count + j) * 4;
      lmm::Quat q = g_joints[j].rotation;
      if (q.w < 0) q = lmm::Quat{-q.w, -q.x, -q.y, -q.z};
      const float got[7] = {g_joints[j].position.x, g_joints[j].position.y, g_joints[j].position.z, q.w, q.x, q.y, q.z};
      const float want[7] = {p[0], p[1], p[2], g[0], g[1], g[2], g[3]};
      for (int k = 0; k < 7; ++k) same = same && std::fabs(got[k] - want[k]) <= 2e-5f;
    }
    if (!same) {
      lmm_write("FAIL pose_fk: frame ");
      lmm_write_u32(static_cast<std::uint32_t>(r));
      line(" ", d.ok() ? "differs from the trainer's forward kinematics" : d.message, "\n");
      return false;
    }
  }
  lmm_write("PASS pose_fk decode_pose: ");
  lmm_write_u32(static_cast<std::uint32_t>(frames));
  lmm_write(" frames within 2e-5 of the trainer's forward kinematics\n");
  return true;
}

// Time per evaluation of case `c` (its first row, repeated) on `kernel`.
void time_case(const GoldenCase& c, micro::Kernel kernel) {
  NetworkRole role = NetworkRole::Decompressor;
  micro::Model m;
  if (!role_named(c.role, &role) || !micro::load(lmm::Span<const std::uint8_t>(c.model, c.model_size), &m, kernel).ok())
    return;
  const lmm::Span<float> ws(g_workspace, micro::workspace_floats(m, role));
  const lmm::Span<const float> in(c.in, c.inputs);
  constexpr std::uint32_t kRepeats = 8;
  (void)micro::evaluate(m, role, in, lmm::Span<float>(g_output, c.outputs), ws);  // warm
  const lmm::micro_test::Ticks t0 = lmm::micro_test::now();
  for (std::uint32_t i = 0; i < kRepeats; ++i)
    (void)micro::evaluate(m, role, in, lmm::Span<float>(g_output, c.outputs), ws);
  const lmm::micro_test::Ticks t1 = lmm::micro_test::now();
  line("TIME ", c.name, " on ", micro::kernel_name(kernel));
  lmm_write(": ");
  lmm_write_u32(static_cast<std::uint32_t>(lmm::micro_test::instructions(t1 - t0) / kRepeats));
  line(" ", lmm::micro_test::unit(), " per evaluation; workspace ");
  lmm_write_u32(static_cast<std::uint32_t>(ws.size() * sizeof(float)));
  lmm_write(" bytes\n");
  // A whole pose: the network, then its y decoded to global transforms (the model's y layout is
  // LaFAN1's, 23 joints).
  if (role != NetworkRole::Decompressor || m.pose_positions < 0 || m.joint_count > kMaxJoints) return;
  const lmm::Span<micro::Transform> out(g_joints, m.joint_count);
  const lmm::micro_test::Ticks t2 = lmm::micro_test::now();
  for (std::uint32_t i = 0; i < kRepeats; ++i) {
    (void)micro::evaluate(m, role, in, lmm::Span<float>(g_output, c.outputs), ws);
    (void)micro::decode_pose(m, lmm::Span<const float>(g_output, c.outputs), out);
  }
  const lmm::micro_test::Ticks t3 = lmm::micro_test::now();
  line("TIME pose (", c.name, " + decode_pose) on ", micro::kernel_name(kernel));
  lmm_write(": ");
  lmm_write_u32(static_cast<std::uint32_t>(lmm::micro_test::instructions(t3 - t2) / kRepeats));
  line(" ", lmm::micro_test::unit(), " per pose, ");
  lmm_write_u32(m.joint_count);
  lmm_write(" joints\n");
}

}  // namespace

int main() {
  lmm::micro_test::start();
  int failures = 0, passes = 0;
  for (const GoldenCase& c : kGoldenCases) {
    for (micro::Kernel kernel : {micro::Kernel::Scalar, micro::Kernel::Dsp}) {
      if (run_case(c, kernel))
        ++passes;
      else
        ++failures;
    }
  }
  if (run_pose_case())
    ++passes;
  else
    ++failures;
  lmm_write("target has DSP instructions: ");
  lmm_write(micro::target_has_dsp() ? "yes\n" : "no\n");
  for (const GoldenCase& c : kGoldenCases)
    if (std::strcmp(c.name, "int8_decompressor_59_512_338") == 0)
      for (micro::Kernel kernel : {micro::Kernel::Scalar, micro::Kernel::Dsp}) time_case(c, kernel);
  lmm::micro_test::report();
  lmm_write("stack used: ");
  lmm_write_u32(lmm_stack_used());
  lmm_write(" bytes\n");
  lmm_write(failures == 0 && passes > 0 ? "lmm micro: PASS (" : "lmm micro: FAIL (");
  lmm_write_u32(static_cast<std::uint32_t>(passes));
  lmm_write(" passed, ");
  lmm_write_u32(static_cast<std::uint32_t>(failures));
  lmm_write(" failed)\n");
  return failures == 0 && passes > 0 ? 0 : 1;
}
