// The error figures of `lmm compare` (tools/compare.cpp: check, add_frame, worst_frames), computed
// in the page from the runtime's decoded poses, so that what the viewer shows is the number the
// tool prints: per frame and joint j >= 1 (joint 0, the simulation bone, excluded) the distance
// between the reconstructed and the original global position in centimetres, taken in double and
// stored as float32; a frame's error is its largest joint error.

// Why MODEL cannot be measured against RAW (compare's check()); null when it can.
export function checkPair(model, raw, modelName, rawName) {
  if (!model.hasDecompressor) return `${modelName} has no decompressor (is it a model.lmm?)`;
  const names = (m) => m.joints.map((j) => j.name).join('\n');
  if (names(model) !== names(raw) || model.poseSize !== raw.poseSize)
    return `${modelName} and ${rawName} have different skeletons or pose layouts`;
  if (model.frameCount !== raw.frameCount)
    return `${modelName} has ${model.frameCount} frames, ${rawName} ${raw.frameCount}`;
  if (model.frameCount === 0) return `${modelName} has no database frames: nothing to compare`;
  if (model.jointCount < 2) return `${modelName} has no joints besides the simulation bone: nothing to compare`;
  try {
    raw.rawFrame(0);
  } catch (e) {
    return `${rawName} has no pose vectors y (is it a raw.lmm?): ${e.message}`;
  }
  return null;
}

// Joint errors of one frame (add_frame): out[j - 1] for joints 1..J-1, float32 values.
// Returns the index into out of the largest (the first joint wins a tie, as compare's).
export function frameErrors(posModel, posRaw, jointCount, out) {
  let worst = 0;
  for (let j = 1; j < jointCount; ++j) {
    const i = 3 * j;
    const dx = posModel[i] - posRaw[i], dy = posModel[i + 1] - posRaw[i + 1], dz = posModel[i + 2] - posRaw[i + 2];
    out[j - 1] = Math.sqrt(dx * dx + dy * dy + dz * dz) * 100.0;  // Float32Array: rounded as static_cast<float>
    if (out[j - 1] > out[worst]) worst = j - 1;
  }
  return worst;
}

// Every frame's joint errors, a thousand frames per step so that the page stays responsive.
// onProgress(done, total) after each step. Frame-major [frame][joint 1..J-1], as compare's Errors.
export async function measureAll(model, raw, onProgress = () => {}) {
  const frames = model.frameCount, joints = model.jointCount - 1;
  const perJoint = new Float32Array(frames * joints);
  const frameMax = new Float32Array(frames);
  const frameJoint = new Uint16Array(frames);  // 1..J-1
  const step = 1000;
  for (let start = 0; start < frames; start += step) {
    const end = Math.min(frames, start + step);
    for (let f = start; f < end; ++f) {
      // Copies: the runtime may hand out views of its memory, which its next call reuses.
      const p = model.decodePose(model.decompressFrame(f)).positions.slice();
      const t = raw.decodePose(raw.rawFrame(f)).positions.slice();
      const row = perJoint.subarray(f * joints, (f + 1) * joints);
      const k = frameErrors(p, t, model.jointCount, row);
      frameMax[f] = row[k];
      frameJoint[f] = k + 1;
    }
    onProgress(end, frames);
    await new Promise((resolve) => setTimeout(resolve, 0));
  }
  let sum = 0;  // in double, in frame-major order, as compare's mean()
  for (const v of perJoint) sum += v;
  return { frames, joints, perJoint, frameMax, frameJoint, mean: sum / perJoint.length };
}

// The `count` frames of largest error, largest first; equal errors keep frame order (a stable
// sort, as compare's worst_frames).
export function worstFrames(m, count) {
  const order = Array.from({ length: m.frames }, (_, f) => f);
  order.sort((a, b) => m.frameMax[b] - m.frameMax[a]);
  return order.slice(0, count).map((f) => ({ frame: f, joint: m.frameJoint[f], error: m.frameMax[f] }));
}

// The top of the colour scale: the largest frame error rounded up to a round number (1, 1.5, 2,
// 2.5, 3, 4, 5, 6 or 8 times a power of ten), so every joint of every frame is on the legend.
export function scaleTop(frameMax) {
  let max = 0;
  for (const v of frameMax) max = Math.max(max, v);
  if (!(max > 0)) return 1;
  const pow = 10 ** Math.floor(Math.log10(max));
  for (const m of [1, 1.5, 2, 2.5, 3, 4, 5, 6, 8]) if (m * pow >= max) return m * pow;
  return 10 * pow;
}

// The colour of an error on the scale 0..top (green, yellow, red), as HSL in sRGB: hue 120 -> 0.
export function errorHsl(err, top) {
  const t = Math.min(1, Math.max(0, err / top));
  return { h: (1 - t) * 120, s: 0.8 + 0.05 * t, l: 0.48 + 0.07 * t };
}

export const ORIGINAL_HSL = { h: 210, s: 0.85, l: 0.58 };
