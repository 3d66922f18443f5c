// bench/pose_time.c's loops through the JS API (wasm/lmm.mjs) instead of the C API: what a page
// pays per pose, the copies between JS arrays and the module's memory included. The same cases,
// iterations, repeats and output lines (pose_time CASE PATH MEDIAN_US MIN_US); outputs go into
// arrays made once (the `out` arguments), as a page at 60 frames a second would.
//   node tests/wasm/pose_time.mjs WASM_DIR simd|scalar MODEL [--inputs IN.f32] [--iterations N] [--repeats R]
import { readFileSync } from "node:fs";
import path from "node:path";
import { performance } from "node:perf_hooks";
import { pathToFileURL } from "node:url";

const [wasmDir, variant, modelPath, ...rest] = process.argv.slice(2);
if (!wasmDir || !["simd", "scalar"].includes(variant) || !modelPath) {
  console.error("usage: pose_time.mjs WASM_DIR simd|scalar MODEL [--inputs IN.f32] [--iterations N] [--repeats R]");
  process.exit(2);
}
let inputsPath = null;
let iterations = 2000;
let repeats = 7;
for (let a = 0; a < rest.length; a += 2) {
  if (rest[a] === "--inputs") inputsPath = rest[a + 1];
  else if (rest[a] === "--iterations") iterations = Number(rest[a + 1]);
  else if (rest[a] === "--repeats") repeats = Number(rest[a + 1]);
  else throw new Error(`pose_time.mjs: unknown argument ${rest[a]}`);
}

const { loadLmm } = await import(pathToFileURL(path.join(wasmDir, "lmm.mjs")).href);
const lmm = await loadLmm({ simd: variant === "simd" });
const model = lmm.loadModel(new Uint8Array(readFileSync(modelPath)), path.basename(modelPath));
const y = new Float32Array(model.poseSize);
const pose = { positions: new Float32Array(model.jointCount * 3), rotations: new Float32Array(model.jointCount * 4) };
let sink = 0;

function repeat(one) {
  const start = performance.now();
  for (let i = 0; i < iterations; ++i) one(i);
  const elapsed = (performance.now() - start) * 1000;
  sink += pose.positions[pose.positions.length - 3];
  return elapsed / iterations;
}

function run(name, one) {
  const warmStart = performance.now(); // the warm-up, as pose_time.c's: 0.3 s at least
  do repeat(one);
  while (performance.now() - warmStart < 300);
  const perPose = [];
  for (let r = 0; r < repeats; ++r) perPose.push(repeat(one));
  perPose.sort((a, b) => a - b);
  console.log(`pose_time ${name} ${lmm.kernelPath} ${perPose[repeats >> 1].toFixed(3)} ${perPose[0].toFixed(3)}`);
}

if (model.frameCount > 0 && model.hasDecompressor)
  run("frame", (i) => model.decodePose(model.decompressFrame(i % model.frameCount, y), pose));
if (model.frameCount > 0) {
  let raw = true;
  try {
    model.rawFrame(0, y);
  } catch {
    raw = false;
  }
  if (raw) run("raw", (i) => model.decodePose(model.rawFrame(i % model.frameCount, y), pose));
}
if (inputsPath) {
  const b = readFileSync(inputsPath);
  const inputs = new Float32Array(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength));
  const width = model.featureSize + model.latentSize;
  const rows = inputs.length / width;
  const xs = [];
  const zs = [];
  for (let r = 0; r < rows; ++r) {
    xs.push(inputs.subarray(r * width, r * width + model.featureSize));
    zs.push(inputs.subarray(r * width + model.featureSize, (r + 1) * width));
  }
  run("network", (i) => model.decodePose(model.decompress(xs[i % rows], zs[i % rows], y), pose));
}
console.error(`pose_time.mjs: checksum ${sink}`);
model.free();
