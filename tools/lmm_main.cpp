// The lmm command: inspect, verify and use model files. Every subcommand has --help.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(_WIN32)
#include <windows.h>
// (windows.h first: shellapi.h needs its types.)
#include <shellapi.h>
#endif

#include "commands.h"
#include "lmm/kernel_path.h"
#include "lmm/model.h"
#include "lmm/version.h"

namespace {

void usage(std::FILE* out) {
  std::fprintf(out,
               "usage: lmm COMMAND [ARGS]   (lmm --version: the library and format versions)\n"
               "\n"
               "commands:\n"
               "  info FILE [--json]        networks, layers, dtypes, bytes, database, kernel path\n"
               "  verify FILE               exit 0 when FILE is a valid model, 1 with the reason otherwise\n"
               "  compare MODEL RAW [--json] [--worst N]  decompress every frame and measure the error\n"
               "                            against RAW (per joint; with --worst, the worst frames and clips)\n"
               "  decompress MODEL --clip N --out FILE.bvh  write a clip's reconstructed motion as BVH\n"
               "  import-holden FILE.bin OUT.lmm  convert a reference-implementation decompressor\n"
               "  eval MODEL IN.f32 OUT.f32 [--role R]  run one network on raw float32 rows\n"
               "  play MODEL --input SCRIPT.json --mode basic|learned  drive a character with a scripted pad\n"
               "\n"
               "LMM_ARCH=PATH forces a kernel path; this build runs these here:");
  for (lmm::KernelPath p : lmm::available_kernel_paths()) std::fprintf(out, " %s", lmm::kernel_path_name(p));
  std::fprintf(out, "\nRun 'lmm COMMAND --help' for a command's options.\n");
}

// The arguments in UTF-8, which the library and the tools take file names in. On Windows the C
// runtime's argv is in the ANSI code page, which loses any character outside it: read the
// command line as UTF-16 and convert.
std::vector<std::string> utf8_arguments(int argc, char** argv) {
#if defined(_WIN32)
  int n = 0;
  LPWSTR* wide = CommandLineToArgvW(GetCommandLineW(), &n);
  if (wide != nullptr && n == argc) {
    std::vector<std::string> out;
    for (int i = 0; i < n; ++i) {
      const int bytes = WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, nullptr, 0, nullptr, nullptr);
      std::string s(bytes > 0 ? static_cast<std::size_t>(bytes - 1) : 0, '\0');
      if (bytes > 1) WideCharToMultiByte(CP_UTF8, 0, wide[i], -1, s.data(), bytes, nullptr, nullptr);
      out.push_back(std::move(s));
    }
    LocalFree(wide);
    return out;
  }
  if (wide != nullptr) LocalFree(wide);
#endif
  return std::vector<std::string>(argv, argv + argc);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  const std::vector<std::string> all = utf8_arguments(argc, argv);
  const std::string& command = all[1];
  std::vector<std::string> args(all.begin() + 2, all.end());
  if (command == "--help" || command == "-h" || command == "help") {
    usage(stdout);
    return 0;
  }
  if (command == "--version" || command == "version") {
    // The library's version and the newest model format it reads: two numbers that move
    // separately (lmm/version.h).
    std::printf("lmm %s (reads .lmm format versions up to %u)\n", lmm::version_string(), unsigned(lmm::kFormatVersion));
    return 0;
  }
  if (command == "info") return lmm::tools::command_info(args);
  if (command == "verify") return lmm::tools::command_verify(args);
  if (command == "compare") return lmm::tools::command_compare(args);
  if (command == "decompress") return lmm::tools::command_decompress(args);
  if (command == "import-holden") return lmm::tools::command_import_holden(args);
  if (command == "eval") return lmm::tools::command_eval(args);
  if (command == "play") return lmm::tools::command_play(args);
  std::fprintf(stderr, "lmm: unknown command '%s'\n\n", command.c_str());
  usage(stderr);
  return 2;
}
