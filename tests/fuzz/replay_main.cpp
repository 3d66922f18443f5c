// Runs fuzz_model.cpp's LLVMFuzzerTestOneInput over files and folders (the seed corpus and the
// regressions: inputs the fuzzer found, minimised), so every ./run test replays them with the
// project's own compiler and, under ./run test --sanitize, ASan and UBSan.
//
//   fuzz_replay [--must-load] PATH... [--may-fail PATH...]
//
// Inputs after --must-load must load as models (the seeds: a corpus that stopped loading would
// fuzz nothing but the verifier); after --may-fail they may be refused. Exit code 0 when every
// input ran as required (a broken promise aborts), 1 when a must-load input did not load, 2 when
// a path cannot be read.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);
extern "C" std::size_t lmm_fuzz_loaded;

namespace fs = std::filesystem;

int main(int argc, char** argv) {
  std::size_t inputs = 0;
  bool must_load = false;
  int failed = 0;
  for (int a = 1; a < argc; ++a) {
    if (std::strcmp(argv[a], "--must-load") == 0 || std::strcmp(argv[a], "--may-fail") == 0) {
      must_load = argv[a][2] == 'm' && argv[a][3] == 'u';
      continue;
    }
    std::error_code ec;
    std::vector<fs::path> files;
    if (fs::is_directory(argv[a], ec)) {
      for (const auto& e : fs::directory_iterator(argv[a], ec))
        if (e.is_regular_file()) files.push_back(e.path());
    } else if (fs::is_regular_file(argv[a], ec)) {
      files.push_back(argv[a]);
    }
    if (files.empty()) {
      std::fprintf(stderr, "fuzz_replay: %s: no files there\n", argv[a]);
      return 2;
    }
    for (const fs::path& p : files) {
      std::ifstream in(p, std::ios::binary);
      const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (in.bad()) {
        std::fprintf(stderr, "fuzz_replay: %s: cannot be read\n", p.string().c_str());
        return 2;
      }
      const std::size_t loaded = lmm_fuzz_loaded;
      LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      ++inputs;
      if (must_load && lmm_fuzz_loaded == loaded) {
        std::fprintf(stderr, "fuzz_replay: %s: does not load as a model\n", p.string().c_str());
        failed = 1;
      }
    }
  }
  std::printf("fuzz_replay: %zu inputs ran, %zu loaded as models\n", inputs, lmm_fuzz_loaded);
  return failed;
}
