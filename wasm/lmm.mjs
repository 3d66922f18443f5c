// lmm's runtime in the browser and in node: a small JS API, written by hand, over the C API
// (include/lmm/lmm_c.h) that the emscripten module exports (wasm/CMakeLists.txt). The module
// comes in two builds beside this file: lmm_wasm_simd (SIMD128 kernels) and lmm_wasm_scalar (for
// engines without SIMD128, which refuse the other whole). README.md, "WebAssembly", shows its use.
//
//   const lmm = await loadLmm({ simd: true });
//   const model = lmm.loadModel(bytes, "model.lmm");
//   const { positions, rotations } = model.decodePose(model.decompressFrame(0));
//
// Every call that fails throws an Error whose message is the runtime's (lmm_last_error_message)
// and whose `code` is the error's name ("truncated", "out_of_range", ...). A model allocates its
// workspace and its input and output buffers in the module once, when loaded: no call after that
// allocates in the module. The Float32Arrays returned are new JS arrays unless an `out` array is
// passed as the last argument (then that one is filled and returned).

const NETWORK_DECOMPRESSOR = 1;
// lmm_transform: rotation (w, x, y, z), then position (x, y, z) (wasm/entry.c checks the layout).
const TRANSFORM_FLOATS = 7;

// The smallest module with a SIMD128 instruction (i8x16.splat, i8x16.popcnt): valid only where
// the engine has SIMD128.
const SIMD_PROBE = new Uint8Array([
  0, 97, 115, 109, 1, 0, 0, 0, 1, 5, 1, 96, 0, 1, 123, 3, 2, 1, 0, 10, 10, 1, 8, 0, 65, 0, 253, 15, 253, 98, 11,
]);

const onNode = typeof process === "object" && typeof process.versions === "object" && !!process.versions.node;

// Whether this engine runs WebAssembly SIMD128 (the lmm_wasm_simd module).
export function simdSupported() {
  return typeof WebAssembly === "object" && WebAssembly.validate(SIMD_PROBE);
}

// The runtime: the SIMD128 build when `simd` is true and the engine has SIMD128, else the scalar one.
export async function loadLmm({ simd = true } = {}) {
  const variant = simd && simdSupported() ? "simd" : "scalar";
  const file = `lmm_wasm_${variant}`;
  const { default: createLmmModule } = await import(`./${file}.mjs`);
  const options = {};
  if (onNode) {
    // Emscripten 3.1.6 would fetch() the .wasm, which node's fetch cannot do for a file: read it here.
    const { readFile } = await import("node:fs/promises");
    options.wasmBinary = await readFile(new URL(`./${file}.wasm`, import.meta.url));
  }
  return new Lmm(await createLmmModule(options), variant);
}

function lmmError(M, code) {
  const error = new Error(M.UTF8ToString(M._lmm_last_error_message()));
  error.code = M.UTF8ToString(M._lmm_error_name(code));
  return error;
}

function malloc(M, bytes) {
  const p = M._malloc(Math.max(bytes, 1));
  if (p === 0) throw new Error(`lmm: out of memory for ${bytes} bytes in the module`);
  return p;
}

function asBytes(bytes) {
  if (bytes instanceof ArrayBuffer || (typeof SharedArrayBuffer !== "undefined" && bytes instanceof SharedArrayBuffer))
    return new Uint8Array(bytes);
  if (ArrayBuffer.isView(bytes)) return new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  throw new TypeError("loadModel: the bytes must be an ArrayBuffer or a Uint8Array");
}

function utf8(text) {
  return new TextEncoder().encode(`${text}\0`);
}

class Lmm {
  constructor(module, variant) {
    const M = module;
    this.module = M; // the emscripten module: every exported C API call (_lmm_...), for what this API leaves out
    this.variant = variant; // "simd" or "scalar": the build that runs
    this.kernelPath = M.UTF8ToString(M._lmm_default_kernel_path()); // "wasm" or "scalar"
    this.version = M.UTF8ToString(M._lmm_version(0, 0, 0));
  }

  // A model from the bytes of a .lmm file (copied: `bytes` may be reused); `name` names it in
  // messages. Throws the runtime's error when the bytes are not a valid model.
  loadModel(bytes, name = "<memory>") {
    const M = this.module;
    const view = asBytes(bytes);
    const label = utf8(name);
    const block = malloc(M, 8 + label.length + view.length); // the handle out-pointer, the name, the bytes
    try {
      M.HEAPU8.set(label, block + 8);
      M.HEAPU8.set(view, block + 8 + label.length);
      const e = M._lmm_model_load_memory_named(block + 8 + label.length, view.length, block + 8, block);
      if (e !== 0) throw lmmError(M, e);
      return new Model(M, M.HEAPU32[block >>> 2], String(name));
    } finally {
      M._free(block);
    }
  }
}

class Model {
  #M;
  #handle;
  #ws = 0;
  #buffer = 0;
  #x = 0;
  #z = 0;
  #y = 0;
  #transforms = 0;

  constructor(M, handle, name) {
    this.#M = M;
    this.#handle = handle;
    this.name = name;
    this.featureSize = M._lmm_model_feature_size(handle);
    this.latentSize = M._lmm_model_latent_size(handle);
    this.poseSize = M._lmm_model_pose_size(handle);
    this.jointCount = M._lmm_model_joint_count(handle);
    this.frameCount = M._lmm_model_frame_count(handle);
    this.fps = M._lmm_model_fps(handle);
    this.hasDecompressor = M._lmm_model_has_network(handle, NETWORK_DECOMPRESSOR) === 1;
    try {
      // One block for every buffer the calls use: x, z, y, the transforms, and the joint query's
      // outputs (offset: 3 floats, name pointer, parent).
      const floats = this.featureSize + this.latentSize + this.poseSize + this.jointCount * TRANSFORM_FLOATS + 5;
      this.#buffer = malloc(M, floats * 4);
      this.#x = this.#buffer;
      this.#z = this.#x + this.featureSize * 4;
      this.#y = this.#z + this.latentSize * 4;
      this.#transforms = this.#y + this.poseSize * 4;
      const query = this.#transforms + this.jointCount * TRANSFORM_FLOATS * 4;
      const wsOut = query + 12;
      const e = M._lmm_workspace_create(handle, 1, wsOut);
      if (e !== 0) throw lmmError(M, e);
      this.#ws = M.HEAPU32[wsOut >>> 2];
      this.joints = [];
      for (let j = 0; j < this.jointCount; ++j) {
        const je = M._lmm_model_joint(handle, j, query + 12, query + 16, query);
        if (je !== 0) throw lmmError(M, je);
        const offset = Array.from(M.HEAPF32.subarray(query >>> 2, (query >>> 2) + 3));
        const namePtr = M.HEAPU32[(query + 12) >>> 2];
        this.joints.push({ name: M.UTF8ToString(namePtr), parent: M.HEAP32[(query + 16) >>> 2], offset });
      }
    } catch (error) {
      this.free();
      throw error;
    }
  }

  // The pose vector y of database frame `frame`, through the decompressor (a model.lmm file).
  decompressFrame(frame, out) {
    const M = this.#live("decompressFrame");
    const f = whole(frame, "decompressFrame");
    this.#check(M, M._lmm_decompress_frame(this.#handle, this.#ws, f, this.#y, this.poseSize));
    return this.#read(this.#y, this.poseSize, out);
  }

  // y = Decompressor(x, z): x has featureSize values, z latentSize.
  decompress(x, z, out) {
    const M = this.#live("decompress");
    this.#write(this.#x, x, this.featureSize, "decompress: x");
    this.#write(this.#z, z, this.latentSize, "decompress: z");
    const [nx, nz, ny] = [this.featureSize, this.latentSize, this.poseSize];
    this.#check(M, M._lmm_decompress(this.#handle, this.#ws, this.#x, nx, this.#z, nz, this.#y, ny));
    return this.#read(this.#y, this.poseSize, out);
  }

  // The stored pose vector y of frame `frame` of a raw pose database (a raw.lmm file).
  rawFrame(frame, out) {
    const M = this.#live("rawFrame");
    this.#check(M, M._lmm_lookup_raw_frame(this.#handle, whole(frame, "rawFrame"), this.#y, this.poseSize));
    return this.#read(this.#y, this.poseSize, out);
  }

  // Global (character-space) transforms of pose vector y: positions (x, y, z per joint) and
  // rotations (w, x, y, z per joint), as lmm_decode_pose gives them.
  decodePose(y, out) {
    const M = this.#live("decodePose");
    this.#write(this.#y, y, this.poseSize, "decodePose: y");
    const n = this.jointCount;
    this.#check(M, M._lmm_decode_pose(this.#handle, this.#ws, this.#y, this.poseSize, 0, this.#transforms, n));
    const positions = out?.positions ?? new Float32Array(n * 3);
    const rotations = out?.rotations ?? new Float32Array(n * 4);
    if (positions.length !== n * 3 || rotations.length !== n * 4)
      throw new RangeError(`decodePose: out needs ${n * 3} positions and ${n * 4} rotations`);
    const t = M.HEAPF32.subarray(this.#transforms >>> 2, (this.#transforms >>> 2) + n * TRANSFORM_FLOATS);
    for (let j = 0; j < n; ++j) {
      const s = j * TRANSFORM_FLOATS;
      rotations[4 * j] = t[s];
      rotations[4 * j + 1] = t[s + 1];
      rotations[4 * j + 2] = t[s + 2];
      rotations[4 * j + 3] = t[s + 3];
      positions[3 * j] = t[s + 4];
      positions[3 * j + 1] = t[s + 5];
      positions[3 * j + 2] = t[s + 6];
    }
    return out ?? { positions, rotations };
  }

  // Gives the model's memory back to the module; the model cannot be used after (a second call
  // does nothing).
  free() {
    const M = this.#M;
    if (this.#ws) M._lmm_workspace_free(this.#ws);
    if (this.#handle) M._lmm_model_free(this.#handle);
    if (this.#buffer) M._free(this.#buffer);
    this.#ws = this.#handle = this.#buffer = 0;
  }

  #live(call) {
    if (!this.#handle) throw new Error(`${call}: ${this.name} was freed`);
    return this.#M;
  }

  #check(M, e) {
    if (e !== 0) throw lmmError(M, e);
  }

  #write(ptr, values, count, what) {
    if (!values || values.length !== count)
      throw new RangeError(`${what} has ${values ? values.length : 0} values, ${this.name} takes ${count}`);
    if (values instanceof Float32Array && values.buffer === this.#M.HEAPF32.buffer && values.byteOffset === ptr) return;
    this.#M.HEAPF32.set(values, ptr >>> 2);
  }

  #read(ptr, count, out) {
    const result = out ?? new Float32Array(count);
    if (result.length !== count) throw new RangeError(`out has ${result.length} values, ${count} are written`);
    result.set(this.#M.HEAPF32.subarray(ptr >>> 2, (ptr >>> 2) + count));
    return result;
  }
}

function whole(frame, call) {
  if (!Number.isInteger(frame) || frame < 0 || frame > 0xffffffff)
    throw new RangeError(`${call}: the frame must be a whole number from 0, not ${frame}`);
  return frame;
}
