// The machine's limits, measured by the suite itself: peak float32 FMA and int8 dot-product
// throughput per instruction set (one core, values in registers), and read bandwidth.
#pragma once

#include <cstddef>
#include <cstdint>

namespace lmm::bench {

// Each runs `iterations` rounds of independent operations and returns a value that depends on
// them (so the compiler cannot drop the work). Multiply-adds per round: see kLimit*Macs.
float fma_peak_avx512(std::int64_t iterations);
float fma_peak_avx2(std::int64_t iterations);
float fma_peak_sse(std::int64_t iterations);
std::int32_t dot_peak_vnni512(std::int64_t iterations);
std::int32_t dot_peak_vnni256(std::int64_t iterations);
std::int32_t dot_peak_avx2_maddubs(std::int64_t iterations);
std::int32_t dot_peak_avx512bw_maddubs(std::int64_t iterations);
// Reads data[0 .. floats) `passes` times, in whole chunks of kBandwidthChunkFloats (64-byte aligned).
float read_bandwidth(const float* data, std::size_t floats, std::int64_t passes);
constexpr std::size_t kBandwidthChunkFloats = 128;
// Reads data[0 .. floats) `passes` times as `streams` equal runs side by side: each step reads
// kStreamStepFloats (256 bytes) from every run in turn, as the int8 single-pose kernel reads the
// blocks of weights it keeps accumulators for (the experiment behind its limit).
float read_streams(const float* data, std::size_t floats, std::size_t streams, std::int64_t passes);
constexpr std::size_t kStreamStepFloats = 64;

// Per round: 12 accumulators x lanes.
constexpr std::int64_t kFmaAccumulators = 12;
constexpr std::int64_t kLimitMacsAvx512 = kFmaAccumulators * 16;
constexpr std::int64_t kLimitMacsAvx2 = kFmaAccumulators * 8;
constexpr std::int64_t kLimitMacsSse = kFmaAccumulators * 4;
constexpr std::int64_t kLimitMacsVnni512 = kFmaAccumulators * 64;
constexpr std::int64_t kLimitMacsVnni256 = kFmaAccumulators * 32;
constexpr std::int64_t kLimitMacsMaddubs = 6 * 32;  // AVX2: six accumulators (see limits_x86.cpp)
constexpr std::int64_t kLimitMacsMaddubs512 = kFmaAccumulators * 64;

}  // namespace lmm::bench
