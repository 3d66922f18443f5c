// The WebAssembly module under node, through the JS API (wasm/lmm.mjs) and, where that has no
// call, through the C API the module exports: the golden vectors with the native tests'
// tolerances (int8 bit for bit: tests/cpp/test_int8.cpp; the PyTorch decompressor:
// test_golden.cpp; the float cases: test_reference.cpp), decodePose against the trainer's forward
// kinematics, database frames, bad models, and no allocation per call. ctest runs it once per
// build (wasm/CMakeLists.txt) with LMM_WASM_DIR (the module's folder), LMM_WASM_DATA
// (tests/wasm/make_data.py's output) and LMM_WASM_VARIANT (simd or scalar).
import assert from "node:assert/strict";
import { existsSync, readFileSync } from "node:fs";
import path from "node:path";
import { test } from "node:test";
import { fileURLToPath, pathToFileURL } from "node:url";

const here = path.dirname(fileURLToPath(import.meta.url));
const wasmDir = process.env.LMM_WASM_DIR;
const data = process.env.LMM_WASM_DATA;
const variant = process.env.LMM_WASM_VARIANT ?? "simd";
assert.ok(wasmDir && data, "LMM_WASM_DIR and LMM_WASM_DATA must be set (ctest sets them)");
const golden = path.join(data, "golden");

const { loadLmm, simdSupported } = await import(pathToFileURL(path.join(wasmDir, "lmm.mjs")).href);
const lmm = await loadLmm({ simd: variant === "simd" });
const M = lmm.module;

const bytesOf = (file) => new Uint8Array(readFileSync(file));
const floatsOf = (file) => {
  const b = readFileSync(file);
  return new Float32Array(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength));
};
const bitsOf = (floats) => new Uint32Array(floats.buffer, floats.byteOffset, floats.length);
const load = (file) => lmm.loadModel(bytesOf(file), path.basename(file));

function goldenCases() {
  return readFileSync(path.join(golden, "index.txt"), "utf8")
    .split("\n")
    .filter((line) => line.trim())
    .map((line) => {
      const [name, role, rows, inputs, outputs] = line.trim().split(/\s+/);
      return { name, role, rows: +rows, inputs: +inputs, outputs: +outputs };
    });
}

const NETWORKS = { compressor: 0, decompressor: 1, stepper: 2, projector: 3 };

// One row through lmm_evaluate_network, and the model's handle and workspace made here (the JS
// API keeps its own private).
function evaluateRows(file, role, rows, inputs, outputs, input) {
  const bytes = bytesOf(file);
  const block = M._malloc(8 + bytes.length + 4 * (inputs + outputs));
  try {
    M.HEAPU8.set(bytes, block + 8);
    const e = M._lmm_model_load_memory(block + 8, bytes.length, block);
    assert.equal(e, 0, M.UTF8ToString(M._lmm_last_error_message()));
    const model = M.HEAPU32[block >>> 2];
    assert.equal(M._lmm_workspace_create(model, 1, block + 4), 0);
    const ws = M.HEAPU32[(block + 4) >>> 2];
    const inPtr = block + 8 + bytes.length;
    const outPtr = inPtr + 4 * inputs;
    const result = new Float32Array(rows * outputs);
    for (let r = 0; r < rows; ++r) {
      M.HEAPF32.set(input.subarray(r * inputs, (r + 1) * inputs), inPtr >>> 2);
      const e = M._lmm_evaluate_network(model, ws, NETWORKS[role], inPtr, inputs, outPtr, outputs);
      assert.equal(e, 0, M.UTF8ToString(M._lmm_last_error_message()));
      result.set(M.HEAPF32.subarray(outPtr >>> 2, (outPtr >>> 2) + outputs), r * outputs);
    }
    M._lmm_workspace_free(ws);
    M._lmm_model_free(model);
    return result;
  } finally {
    M._free(block);
  }
}

test("the build asked for, its kernel path and version", () => {
  assert.equal(lmm.variant, variant);
  if (variant === "simd") assert.ok(simdSupported(), "node runs SIMD128");
  assert.equal(lmm.kernelPath, variant === "simd" ? "wasm" : "scalar");
  assert.equal(lmm.version, readFileSync(path.join(here, "../../VERSION"), "utf8").trim());
});

test("every golden case, through the C API (lmm_evaluate_network) and the JS API", () => {
  const cases = goldenCases();
  assert.ok(cases.length >= 8, `only ${cases.length} golden cases`);
  let int8 = 0;
  for (const c of cases) {
    const base = path.join(golden, c.name);
    const input = floatsOf(`${base}.in.f32`);
    const expected = floatsOf(`${base}.out.f32`);
    assert.equal(input.length, c.rows * c.inputs, c.name);
    assert.equal(expected.length, c.rows * c.outputs, c.name);
    const got = evaluateRows(`${base}.lmm`, c.role, c.rows, c.inputs, c.outputs, input);
    // The JS API's decompress for decompressors: (x, z) split from the row.
    let js = null;
    if (c.role === "decompressor") {
      const model = load(`${base}.lmm`);
      assert.equal(model.featureSize + model.latentSize, c.inputs);
      js = new Float32Array(c.rows * c.outputs);
      for (let r = 0; r < c.rows; ++r) {
        const row = input.subarray(r * c.inputs, (r + 1) * c.inputs);
        const out = js.subarray(r * c.outputs, (r + 1) * c.outputs);
        model.decompress(row.subarray(0, model.featureSize), row.subarray(model.featureSize), out);
      }
      model.free();
    }
    if (c.name.startsWith("int8_")) {
      // Bit for bit with the trainer's integer emulation, on every path (test_int8.cpp).
      ++int8;
      assert.deepEqual(bitsOf(got), bitsOf(expected), `${c.name}: not bit-identical`);
      if (js) assert.deepEqual(bitsOf(js), bitsOf(expected), `${c.name}: JS API not bit-identical`);
    } else if (c.name.startsWith("torch_")) {
      // PyTorch's outputs, in normalised units: |y - torch_y| / std <= 1e-4 (test_golden.cpp).
      const ystd = floatsOf(`${base}.ystd.f32`);
      for (const values of [got, js]) {
        for (let i = 0; i < values.length; ++i) {
          const err = Math.abs(values[i] - expected[i]) / ystd[i % c.outputs];
          assert.ok(err <= 1e-4, `${c.name}: row ${Math.floor(i / c.outputs)} output ${i % c.outputs}: ${err}`);
        }
      }
    } else {
      // numpy's float64, within 1e-5 relative (test_reference.cpp's tolerance).
      for (const values of js ? [got, js] : [got]) {
        for (let i = 0; i < values.length; ++i) {
          const tol = 1e-5 * Math.max(1, Math.abs(expected[i]));
          assert.ok(Math.abs(values[i] - expected[i]) <= tol, `${c.name}: value ${i}: ${values[i]} vs ${expected[i]}`);
        }
      }
    }
  }
  assert.ok(int8 >= 4, `only ${int8} int8 cases`);
});

test("decodePose gives the trainer's forward kinematics (pose_fk)", () => {
  const base = path.join(golden, "pose_fk");
  const model = load(`${base}.lmm`);
  const y = floatsOf(`${base}.y.f32`);
  const gpos = floatsOf(`${base}.gpos.f32`);
  const grot = floatsOf(`${base}.grot.f32`);
  const n = model.jointCount;
  const rows = y.length / model.poseSize;
  assert.ok(n > 5 && rows >= 1);
  assert.equal(gpos.length, rows * n * 3);
  assert.equal(grot.length, rows * n * 4);
  const out = { positions: new Float32Array(n * 3), rotations: new Float32Array(n * 4) };
  for (let r = 0; r < rows; ++r) {
    const pose = model.decodePose(y.subarray(r * model.poseSize, (r + 1) * model.poseSize), out);
    assert.equal(pose, out);
    for (let j = 0; j < n; ++j) {
      for (let k = 0; k < 3; ++k) {
        const e = gpos[(r * n + j) * 3 + k];
        assert.ok(Math.abs(pose.positions[3 * j + k] - e) <= 2e-5, `frame ${r} joint ${j} position ${k}`);
      }
      const sign = pose.rotations[4 * j] < 0 ? -1 : 1; // q and -q are one rotation
      for (let k = 0; k < 4; ++k) {
        const e = grot[(r * n + j) * 4 + k];
        assert.ok(Math.abs(sign * pose.rotations[4 * j + k] - e) <= 2e-5, `frame ${r} joint ${j} rotation ${k}`);
      }
    }
  }
  const fresh = model.decodePose(y.subarray(0, model.poseSize));
  assert.ok(fresh.positions instanceof Float32Array && fresh.positions.length === n * 3);
  assert.ok(fresh.rotations instanceof Float32Array && fresh.rotations.length === n * 4);
  model.free();
});

test("a database: its sizes, skeleton, frames and stored poses", () => {
  const model = load(path.join(data, "db.lmm"));
  const xs = floatsOf(path.join(data, "db.x.f32"));
  const zs = floatsOf(path.join(data, "db.z.f32"));
  const ys = floatsOf(path.join(data, "db.y.f32"));
  const { featureSize: nx, latentSize: nz, poseSize: ny, frameCount: frames } = model;
  assert.equal(frames, 90);
  assert.equal(model.jointCount, 6);
  assert.equal(nz, 8);
  assert.ok(model.hasDecompressor);
  assert.ok(model.fps > 0);
  assert.equal(xs.length, frames * nx);
  assert.equal(zs.length, frames * nz);
  assert.equal(ys.length, frames * ny);
  assert.equal(model.joints.length, model.jointCount);
  model.joints.forEach((joint, j) => {
    assert.equal(typeof joint.name, "string");
    assert.ok(joint.name.length > 0);
    assert.ok(j === 0 ? joint.parent === -1 : joint.parent >= 0 && joint.parent < j, `joint ${j}'s parent`);
    assert.equal(joint.offset.length, 3);
    assert.ok(joint.offset.every(Number.isFinite));
  });
  for (const f of [0, 1, 45, frames - 1]) {
    // A stored float frame is decompress(its x, its z): the same kernels, the same bits.
    const frame = model.decompressFrame(f);
    const direct = model.decompress(xs.subarray(f * nx, (f + 1) * nx), zs.subarray(f * nz, (f + 1) * nz));
    assert.equal(frame.length, ny);
    assert.deepEqual(bitsOf(frame), bitsOf(direct), `frame ${f}`);
    assert.deepEqual(bitsOf(model.rawFrame(f)), bitsOf(ys.subarray(f * ny, (f + 1) * ny)), `raw frame ${f}`);
    const pose = model.decodePose(frame);
    assert.ok(pose.positions.every(Number.isFinite) && pose.rotations.every(Number.isFinite));
  }
  assert.throws(() => model.decompressFrame(frames), (e) => e.code === "out_of_range" && e.message.length > 0);
  assert.throws(() => model.rawFrame(frames), { code: "out_of_range" });
  assert.throws(() => model.decompressFrame(-1), RangeError);
  assert.throws(() => model.decompressFrame(1.5), RangeError);
  assert.throws(() => model.decompress(new Float32Array(nx - 1), new Float32Array(nz)), /x has \d+ values/);
  assert.throws(() => model.decodePose(new Float32Array(ny + 1)), /y has \d+ values/);
  const bad = new Float32Array(nx);
  bad[0] = NaN;
  assert.throws(() => model.decompress(bad, new Float32Array(nz)), { code: "invalid_argument" });
  model.free();

  // A model without a database, or without stored poses.
  const net = load(path.join(golden, "int8_decompressor_59_512_338.lmm"));
  assert.equal(net.frameCount, 0);
  assert.throws(() => net.decompressFrame(0), { code: "missing_data" });
  assert.throws(() => net.rawFrame(0), (e) => e.code === "missing_data" && /pose vectors y/.test(e.message));
  net.free();
});

test("a bad model throws the runtime's message and leaves the module working", () => {
  const file = path.join(data, "db.lmm");
  const good = bytesOf(file);
  const before = load(file).decompressFrame(3);
  const cases = [
    [good.subarray(0, good.length - 1), "truncated", /walk\.lmm: truncated/],
    [good.subarray(0, 11), "truncated", /walk\.lmm: only 11 bytes/],
    [new Uint8Array(0), "truncated", /walk\.lmm: the file is empty/],
    [Uint8Array.from(good, (b, i) => (i === 8 ? b ^ 0xff : b)), "wrong_identifier", /walk\.lmm: not an lmm model/],
    [Uint8Array.from([...good, 0]), "corrupt_file", /walk\.lmm: 1 unexpected bytes after/],
  ];
  for (const [bytes, code, message] of cases) {
    assert.throws(
      () => lmm.loadModel(bytes, "walk.lmm"),
      (e) => e instanceof Error && e.code === code && message.test(e.message),
    );
  }
  assert.throws(() => lmm.loadModel("not bytes", "walk.lmm"), TypeError);
  // An ArrayBuffer works as well as a Uint8Array, and the module still gives the same frame.
  const model = lmm.loadModel(good.slice().buffer, "walk.lmm");
  assert.equal(model.name, "walk.lmm");
  assert.deepEqual(bitsOf(model.decompressFrame(3)), bitsOf(before));
  model.free();
});

test("calls allocate nothing in the module; a freed model refuses calls", () => {
  const model = load(path.join(data, "bench.lmm"));
  const y = new Float32Array(model.poseSize);
  const pose = { positions: new Float32Array(model.jointCount * 3), rotations: new Float32Array(model.jointCount * 4) };
  const probe = () => {
    const p = M._malloc(64);
    M._free(p);
    return p;
  };
  for (let i = 0; i < 10; ++i) model.decodePose(model.decompressFrame(i, y), pose); // first calls
  const heap = M.HEAPU8.buffer.byteLength;
  const next = probe();
  for (let i = 0; i < 2000; ++i) {
    model.decodePose(model.decompressFrame(i % model.frameCount, y), pose);
    model.decodePose(model.rawFrame(i % model.frameCount, y), pose);
  }
  assert.equal(M.HEAPU8.buffer.byteLength, heap);
  assert.equal(probe(), next, "the next allocation moved: a call allocated");
  model.free();
  model.free();
  assert.throws(() => model.decompressFrame(0), /bench\.lmm was freed/);
});

const noScalar = !existsSync(path.join(wasmDir, "lmm_wasm_scalar.wasm"));
test("simd: false gives the scalar build", { skip: noScalar && "no scalar build yet" }, async () => {
  const scalar = await loadLmm({ simd: false });
  assert.equal(scalar.variant, "scalar");
  assert.equal(scalar.kernelPath, "scalar");
  // The int8 network gives the same bits on either build.
  const file = path.join(golden, "int8_decompressor_59_512_338.lmm");
  const a = load(file);
  const b = scalar.loadModel(bytesOf(file), "int8");
  const x = new Float32Array(a.featureSize).map((_, i) => Math.sin(i));
  const z = new Float32Array(a.latentSize).map((_, i) => Math.cos(i));
  assert.deepEqual(bitsOf(a.decompress(x, z)), bitsOf(b.decompress(x, z)));
  a.free();
  b.free();
});
