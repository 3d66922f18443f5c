// lmm view's entry point: loads the WASM runtime (wasm/lmm.mjs, copied beside the bundle by
// view/build.mjs), opens the model + raw pair the server offers (/pair.json, from ./run view) or
// one the user picks or drops, measures every frame as `lmm compare` does, and plays the original
// beside the reconstruction. window.lmmView exposes the state and the exact numbers to tests.
import * as THREE from 'three';
import { checkPair, errorHsl, measureAll, ORIGINAL_HSL, scaleTop, worstFrames } from './errors.js';
import { Stage } from './scene.js';
import { SkeletonView } from './skeleton.js';
import * as ui from './ui.js';

const WORST_LISTED = 10;

const api = (window.lmmView = {
  ready: false,   // true once a pair is measured and drawn
  error: null,    // the last error shown, as text
  loads: 0,       // pairs opened so far (ready again after a pick: loads went up)
  frame: 0,
  mode: 'side',
});

let lmm = null;       // the runtime (loadLmm)
let stage = null;
let pair = null;      // the open pair: { model, raw, m (measureAll's), top, original, recon, names, offset, box }
let playing = false, clock = 0, lastTime = 0;

function fail(message) {
  api.error = message;
  api.ready = false;
  document.body.dataset.ready = 'false';
  ui.showStatus(message, { error: true });
  console.error(`lmm view: ${message}`);
}

async function boot() {
  stage = new Stage(document.getElementById('viewport'), document.getElementById('labels'));
  ui.bindFiles(openFiles);
  try {
    const { loadLmm } = await import(new URL('./wasm/lmm.mjs', import.meta.url).href);
    lmm = await loadLmm({ simd: true });
  } catch (e) {
    fail(`could not load the WASM runtime (wasm/lmm.mjs; ./run view builds it with ./run cross wasm): ${e.message}`);
    return;
  }
  api.kernelPath = lmm.kernelPath;
  api.version = lmm.version;
  let offered;
  try {
    const r = await fetch('pair.json');
    if (!r.ok) throw new Error(`${r.status}`);
    offered = await r.json();
  } catch {
    ui.showStatus('pick a model.lmm and its raw.lmm (open model + raw…), or drop them on the page');
    return;
  }
  try {
    const [model, raw] = await Promise.all([offered.model, offered.raw].map(fetchFile));
    await open(model.bytes, offered.model.name, raw.bytes, offered.raw.name);
  } catch (e) {
    fail(e.message);
  }
}

async function fetchFile({ url, name }) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${name}: ${(await r.text()).trim() || `HTTP ${r.status}`}`);
  return { bytes: new Uint8Array(await r.arrayBuffer()) };
}

// Two files, in either order: the one with a decompressor is the model.
async function openFiles(files) {
  if (!lmm) return fail('the WASM runtime is not loaded');
  if (files.length !== 2) return fail(`pick two files, a model.lmm and its raw.lmm (got ${files.length})`);
  try {
    const read = async (f) => ({ name: f.name, bytes: new Uint8Array(await f.arrayBuffer()) });
    const loaded = await Promise.all(files.map(read));
    const probe = loaded.map((f) => {
      const m = lmm.loadModel(f.bytes, f.name);
      const decompressor = m.hasDecompressor;
      m.free();
      return decompressor;
    });
    let [a, b] = loaded;
    if (probe[0] === probe[1] ? /raw/i.test(a.name) : probe[1]) [a, b] = [b, a];
    await open(a.bytes, a.name, b.bytes, b.name);
  } catch (e) {
    fail(e.message);
  }
}

async function open(modelBytes, modelName, rawBytes, rawName) {
  api.ready = false;
  document.body.dataset.ready = 'false';
  pause();
  close();
  ui.showStatus(`loading ${modelName} and ${rawName}…`);
  const model = lmm.loadModel(modelBytes, modelName);
  let raw;
  try {
    raw = lmm.loadModel(rawBytes, rawName);
  } catch (e) {
    model.free();
    throw e;
  }
  let m;
  try {
    const problem = checkPair(model, raw, modelName, rawName);
    if (problem) throw new Error(problem);
    m = await measureAll(model, raw, (done, total) =>
      ui.showStatus(`measuring: decompressing ${done} of ${total} frames…`));
  } catch (e) {
    model.free();
    raw.free();
    throw e;
  }
  const top = scaleTop(m.frameMax);
  const original = new SkeletonView(model.joints, { radius: 0.026, boneRadius: 0.011 });
  const recon = new SkeletonView(model.joints);
  original.setColours(() => ORIGINAL_HSL);
  stage.add(original.group);
  stage.add(recon.group);
  const names = model.joints.map((j) => j.name);
  const worst = worstFrames(m, Math.min(WORST_LISTED, m.frames)).map((w) => ({ ...w, joint: names[w.joint] }));
  pair = { model, raw, m, top, original, recon, names, worst, modelName, rawName };

  Object.assign(api, {
    modelName, rawName,
    frames: m.frames,
    fps: model.fps,
    jointCount: m.joints,                  // joints measured: 1..J-1, as lmm compare's "joints"
    skeletonJointCount: model.jointCount,  // J, the simulation bone included
    jointNames: names,
    errors: Array.from(m.frameMax),        // each frame's error (cm), as compare's error_cm
    meanError: m.mean,                     // compare's mean_joint_error_cm
    scaleTopCm: top,
    worst,
  });
  ui.showInfo({
    pairName: `${modelName}  ·  ${rawName}`, joints: m.joints, frames: m.frames, fps: model.fps, mean: m.mean,
    runtime: `lmm ${lmm.version}, ${lmm.kernelPath}`,
  });
  ui.showLegend(top);
  ui.showWorst(worst, (f) => { pause(); setFrame(f); frameOn(f); });
  ui.bindControls(m.frames, {
    onScrub: (f) => { pause(); setFrame(f); },
    onPlayToggle: () => (playing ? pause() : play()),
    onMode: setMode,
    onStep: (d) => { pause(); setFrame((api.frame + d + m.frames) % m.frames); },
    onFrameCamera: () => frameOn(api.frame),
  });
  ui.showPlaying(false);
  layout(api.mode);
  setFrame(0);
  ui.showStatus('');
  api.error = null;
  api.loads += 1;
  api.ready = true;
  document.body.dataset.ready = 'true';
}

function close() {
  if (!pair) return;
  stage.remove(pair.original.group);
  stage.remove(pair.recon.group);
  pair.model.free();
  pair.raw.free();
  pair = null;
}

function decode(f) {
  const { model, raw } = pair;
  return {
    recon: model.decodePose(model.decompressFrame(f)).positions.slice(),  // copies, as in measureAll
    original: raw.decodePose(raw.rawFrame(f)).positions.slice(),
  };
}

function setFrame(f) {
  if (!pair) return;
  const { m, recon, original, top, names } = pair;
  f = Math.max(0, Math.min(m.frames - 1, Math.round(f)));
  api.frame = f;
  const p = decode(f);
  original.update(p.original);
  recon.update(p.recon);
  const row = m.perJoint.subarray(f * m.joints, (f + 1) * m.joints);
  recon.setColours((j) => errorHsl(row[j - 1], top));
  const joint = names[m.frameJoint[f]];
  ui.showFrame({ frame: f, frames: m.frames, fps: pair.model.fps, error: m.frameMax[f], joint });
  stage.requestRender();
}

// Side by side: the original at -x, the reconstruction at +x (left and right of a camera on +z),
// far enough apart that they never touch; overlay: both at the origin, the original see-through.
// The camera frames where the joints are in most frames (the 3rd to 97th percentile over 60
// frames spread over the database), so that one climb or fall does not shrink every other frame.
function layout(mode) {
  const { m, original, recon, names } = pair;
  const samples = Math.min(m.frames, 60);
  const xs = [], ys = [], zs = [];
  for (let i = 0; i < samples; ++i) {
    const p = decode(Math.floor((i * (m.frames - 1)) / Math.max(1, samples - 1)));
    for (const pos of [p.original, p.recon])
      for (let j = 1; j < names.length; ++j) {
        xs.push(pos[3 * j]);
        ys.push(pos[3 * j + 1]);
        zs.push(pos[3 * j + 2]);
      }
  }
  const [x, y, z] = [xs, ys, zs].map((a) => quantiles(a, 0.03, 0.97));
  const offset = mode === 'side' ? Math.max(0.45, Math.max(-x[0], x[1]) + 0.25) : 0;
  original.group.position.x = -offset;
  recon.group.position.x = offset;
  original.setOpacity(mode === 'overlay' ? 0.45 : 1);
  pair.offset = offset;
  pair.box = new THREE.Box3(new THREE.Vector3(x[0] - offset - 0.1, Math.min(0, y[0]), z[0] - 0.1),
    new THREE.Vector3(x[1] + offset + 0.1, y[1] + 0.1, z[1] + 0.1));
  aim(pair.box);
}

// The layout's box and frame f's pose: what a jump to a listed frame shows.
function frameOn(f) {
  const box = pair.box.clone(), v = new THREE.Vector3(), p = decode(f);
  for (const [pos, dx] of [[p.original, -pair.offset], [p.recon, pair.offset]])
    for (let j = 1; j < pair.names.length; ++j) box.expandByPoint(v.fromArray(pos, 3 * j).setX(pos[3 * j] + dx));
  aim(box);
}

function aim(box) {
  stage.frame(box);
  const head = box.max.y + 0.1, offset = pair.offset;
  stage.setLabels(offset > 0
    ? [{ text: 'original', position: new THREE.Vector3(-offset, head, 0) },
      { text: 'reconstruction', position: new THREE.Vector3(offset, head, 0) }]
    : [{ text: 'original (see-through) + reconstruction', position: new THREE.Vector3(0, head, 0) }]);
}

function quantiles(values, ...ps) {
  const sorted = Float64Array.from(values).sort();
  return ps.map((p) => sorted[Math.round(p * (sorted.length - 1))]);
}

function setMode(mode) {
  api.mode = mode;
  ui.showMode(mode);
  if (pair) layout(mode);
}

function play() {
  if (!pair || playing) return;
  playing = true;
  clock = api.frame / pair.model.fps;
  lastTime = performance.now();
  ui.showPlaying(true);
  requestAnimationFrame(tick);
}

function pause() {
  playing = false;
  ui.showPlaying(false);
}

// Playback at the model's fps, from the wall clock (frames are skipped when drawing is slow).
function tick(now) {
  if (!playing || !pair) return;
  clock += (now - lastTime) / 1000;
  lastTime = now;
  const f = Math.floor(clock * pair.model.fps) % pair.m.frames;
  if (f !== api.frame) setFrame(f);
  requestAnimationFrame(tick);
}

Object.assign(api, {
  setFrame: (f) => { pause(); setFrame(f); },
  setMode,
  play,
  pause,
  frameError: (f) => pair.m.frameMax[f],
  frameJoint: (f) => pair.names[pair.m.frameJoint[f]],
  jointErrors: (f) => Array.from(pair.m.perJoint.subarray(f * pair.m.joints, (f + 1) * pair.m.joints)),
});

boot();
