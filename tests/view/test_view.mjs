// The viewer in a real browser: makes a small LaFAN1 model (two short takes, the demo's network
// shape, a short fit), measures it with `lmm compare`, opens the page in Debian's headless
// Chromium through playwright-core, and checks that the page reports no errors, that the joint
// count and every frame's error it computes, shows and lists equal lmm compare's, that its
// controls work, and that its screenshot (build/view/screenshot.png) shows both skeletons.
//
//   ./run view --test    (builds the WASM runtime and the host tools, runs npm ci, then this)
//
// Environment: LMM_BUILD_DIR (default build/), LMM_BIN (default $LMM_BUILD_DIR/tools/lmm),
// LMM_WASM_DIR (default $LMM_BUILD_DIR-wasm/wasm), LMM_DATA (default ../shared/mocap),
// LMM_CHROMIUM (default /usr/bin/chromium), PY (default /usr/bin/python3), LMM_VIEW_TAKES
// (default two LaFAN1 takes), LMM_VIEW_SCREENSHOT (default $LMM_BUILD_DIR/view/screenshot.png),
// LMM_VIEW_MODEL and LMM_VIEW_RAW (both: test that pair instead of training one).
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { after, before, test } from 'node:test';
import { fileURLToPath } from 'node:url';

const ROOT = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
const BUILD = process.env.LMM_BUILD_DIR || join(ROOT, 'build');
const LMM = process.env.LMM_BIN || join(BUILD, 'tools', 'lmm');
const WASM = process.env.LMM_WASM_DIR || join(`${BUILD}-wasm`, 'wasm');
const DATA = process.env.LMM_DATA || resolve(ROOT, '..', 'shared', 'mocap');
const CHROMIUM = process.env.LMM_CHROMIUM || '/usr/bin/chromium';
const PY = process.env.PY || '/usr/bin/python3';
const WORK = join(BUILD, 'view-test');
const PAGE = join(BUILD, 'view');
const SCREENSHOT = process.env.LMM_VIEW_SCREENSHOT || join(PAGE, 'screenshot.png');
// LMM_VIEW_TAKES (comma-separated, under LMM_DATA) picks other takes: the README's picture,
// docs/images/view.png, is this test's screenshot on CMU's takes, whose terms allow sharing it
// (LaFAN1's licence allows no derivatives, so renders of it stay out of the repository).
const TAKES = process.env.LMM_VIEW_TAKES ? process.env.LMM_VIEW_TAKES.split(',')
  : ['lafan1/walk4_subject1.bvh', 'lafan1/multipleActions1_subject1.bvh'];

// The view's own packages (view/node_modules, from npm ci).
const require = createRequire(join(ROOT, 'view', 'package.json'));
const { chromium } = require('playwright-core');
const { PNG } = require('pngjs');
const { buildView } = await import('../../view/build.mjs');
const { startServer } = await import('../../view/serve.mjs');

let compare, scalar, perFrame, server, url, context, page, profile;
const problems = [];  // console errors and page errors, over the whole run

function trainer(...args) {
  const t0 = Date.now();
  const r = spawnSync(PY, ['-m', 'lmm_train', ...args], {
    cwd: ROOT,
    encoding: 'utf8',
    env: { ...process.env, PYTHONPATH: join(ROOT, 'train'), OPENBLAS_NUM_THREADS: '1', LMM_DATA: DATA },
  });
  if (r.status !== 0) throw new Error(`lmm_train ${args[0]} failed (${r.status ?? r.error}):\n${r.stdout}${r.stderr}`);
  return (Date.now() - t0) / 1000;
}

// LMM_VIEW_MODEL and LMM_VIEW_RAW: an existing pair (./run demo's build/demo/model.lmm and raw.lmm)
// instead of the small model the test trains.
const GIVEN = process.env.LMM_VIEW_MODEL && process.env.LMM_VIEW_RAW;
const MODEL = GIVEN ? resolve(process.env.LMM_VIEW_MODEL) : join(WORK, 'model.lmm');
const RAW = GIVEN ? resolve(process.env.LMM_VIEW_RAW) : join(WORK, 'raw.lmm');

before(async () => {
  for (const take of GIVEN ? [] : TAKES)
    if (!existsSync(join(DATA, take)))
      throw new Error(`no ${join(DATA, take)}: the viewer's test trains on LaFAN1. Get it from ` +
        'https://github.com/ubisoft/ubisoft-laforge-animation-dataset (unzip lafan1.zip into ' +
        `${join(DATA, 'lafan1')}), or point LMM_DATA at a folder with lafan1/`);
  const needed = [['lmm tool', LMM, './run build'], ['WASM runtime', join(WASM, 'lmm.mjs'), './run cross wasm']];
  for (const [what, path, how] of needed)
    if (!existsSync(path)) throw new Error(`no ${what} at ${path}: ${how} builds it (./run view --test does both)`);
  if (!existsSync(CHROMIUM)) throw new Error(`no ${CHROMIUM}: apt-get install chromium (or set LMM_CHROMIUM)`);

  if (GIVEN) {
    for (const path of [MODEL, RAW]) if (!existsSync(path)) throw new Error(`no ${path} (LMM_VIEW_MODEL, LMM_VIEW_RAW)`);
    console.log(`# given pair: ${MODEL}, ${RAW}`);
  } else {
    // A demo-shaped model (27 + 32 -> 512 -> 338) on 1,392 frames of two takes: seconds, not minutes.
    rmSync(WORK, { recursive: true, force: true });
    mkdirSync(WORK, { recursive: true });
    const db = join(WORK, 'db.npz');
    const times = [
      trainer('database', ...TAKES, '--max-frames', '450', '--out', db),
      trainer('fit', db, '--out', join(WORK, 'fit'), '--iterations', '800', '--latent', '32', '--compressor',
        '256,256', '--decompressor', '512', '--batch', '16', '--decay-every', '100', '--hard-every', '400',
        '--checkpoint-every', '800', '--no-plot'),
      trainer('export', db, join(WORK, 'fit'), '--out', WORK),
    ];
    console.log(`# test model: database ${times[0]} s, fit ${times[1]} s, export ${times[2]} s`);
  }

  // lmm compare's figures, every frame in its worst-frames list (largest first): on this machine's
  // best kernel path, and on the scalar one (LMM_ARCH=scalar), whose sums run in the order of the
  // WASM build's (SIMD128 or scalar), so that every figure must be bit-equal to the page's.
  const runCompare = (arch) => JSON.parse(execFileSync(LMM,
    ['compare', MODEL, RAW, '--json', '--worst', '1000000'],
    { encoding: 'utf8', maxBuffer: 1 << 28, env: { ...process.env, LMM_ARCH: arch } }));
  compare = runCompare('auto');
  scalar = runCompare('scalar');
  perFrame = new Map(compare.worst_frames.map((w) => [w.database_frame, w]));
  assert.equal(perFrame.size, compare.frames);

  await buildView({ out: PAGE, wasm: WASM });
  ({ server, url } = await startServer({
    root: PAGE, model: MODEL, raw: RAW, port: 0,
  }));
  profile = mkdtempSync(join(tmpdir(), 'lmm-view-chromium-'));
  context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1280, height: 760 },
    args: ['--headless=new', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update',
      '--disable-sync'],
  });
  page = context.pages()[0] || (await context.newPage());
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  // Nothing but the local server: any other request is a failure (the page must need no network).
  await context.route((u) => !u.href.startsWith(url), (r) => {
    problems.push(`request outside: ${r.request().url()}`);
    r.abort();
  });
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.lmmView.ready || window.lmmView.error, null, { timeout: 120000 });
  console.log(`# page ready in ${(Date.now() - t0) / 1000} s (${compare.frames} frames measured in the page)`);
});

after(async () => {
  await context?.close();
  server?.close();
  if (profile) rmSync(profile, { recursive: true, force: true });
});

const view = (fn, arg) => page.evaluate(fn, arg);
const close = (a, b, tol = 1e-4) => Math.abs(a - b) <= tol;

// The page's text shows 3 decimals: it must be compare's value printed so, or one of its
// neighbours when the two differ by float rounding on either side of a half.
function assertShown(text, expected, what) {
  const m = /^(-?\d+\.\d{3}) cm$/.exec(text);
  assert.ok(m, `${what}: '${text}' is not 'N.NNN cm'`);
  assert.ok(m[1] === expected.toFixed(3) || close(Number(m[1]), expected, 0.0005 + 1e-4),
    `${what}: the page shows ${m[1]}, lmm compare ${expected}`);
}

test('the page loads with no errors and shows the joint count', async () => {
  assert.equal(await view(() => window.lmmView.error), null);
  assert.deepEqual(problems, []);
  assert.equal(await view(() => window.lmmView.jointCount), compare.joints);
  assert.equal(await page.textContent('#joint-count'), String(compare.joints));
  assert.equal(await view(() => window.lmmView.frames), compare.frames);
  assert.equal(await page.getAttribute('body', 'data-ready'), 'true');
});

test("every frame's error and the mean equal lmm compare's", async () => {
  const errors = await view(() => window.lmmView.errors);
  const mean = await view(() => window.lmmView.meanError);
  assert.equal(errors.length, compare.frames);
  // The scalar path first: its sums run in the WASM build's order, so every frame must be equal.
  // The best path's float kernels sum in another order (FMA, blocking): within 1e-3 cm (10 um)
  // there (seen: 5.2e-5 cm on the test's model, 1.44e-4 cm over the demo's 162,542 frames).
  for (const c of [scalar, compare]) {
    let exact = 0, largest = 0;
    for (const w of c.worst_frames) {
      largest = Math.max(largest, Math.abs(errors[w.database_frame] - w.error_cm));
      if (Math.fround(w.error_cm) === errors[w.database_frame]) ++exact;  // JSON's %.9g: a float exactly
    }
    console.log(`# against lmm compare on ${c.kernel_path}: ${exact} of ${c.frames} frame errors bit-equal, largest ` +
      `difference ${largest.toExponential(2)} cm; mean ${mean} against ${c.mean_joint_error_cm}`);
    assert.ok(largest <= (c === scalar ? 1e-4 : 1e-3),
      `a frame error differs from lmm compare's (${c.kernel_path}) by ${largest} cm`);
    assert.ok(close(mean, c.mean_joint_error_cm), `mean ${mean} against lmm compare's ${c.mean_joint_error_cm}`);
    if (c === scalar) {
      assert.equal(exact, c.frames, 'the page and lmm compare on the scalar path are not bit-equal on every frame');
      assert.ok(close(mean, c.mean_joint_error_cm, 1e-8 * c.mean_joint_error_cm));
    }
  }
  assertShown(await page.textContent('#mean-error'), compare.mean_joint_error_cm, 'mean error');
});

test("the error shown for a frame is lmm compare's (the worst, the median, the first, the last)", async () => {
  const order = compare.worst_frames;
  const frames = [order[0], order[1], order[Math.floor(order.length / 2)], perFrame.get(0),
    perFrame.get(compare.frames - 1)];
  for (const w of frames) {
    await page.locator('#scrub').fill(String(w.database_frame));
    const el = page.locator('#frame-error');
    assert.equal(await el.getAttribute('data-frame'), String(w.database_frame));
    assertShown(await el.textContent(), w.error_cm, `frame ${w.database_frame}`);
    const exact = Number(await el.getAttribute('data-error-cm'));
    assert.ok(close(exact, w.error_cm), `frame ${w.database_frame}: ${exact} against lmm compare's ${w.error_cm}`);
    assert.equal(await page.textContent('#frame-joint'), w.joint);
  }
});

test("the worst frames list is lmm compare's, and a click jumps there", async () => {
  const listed = await page.$$eval('#worst-list button',
    (bs) => bs.map((b) => ({ frame: Number(b.dataset.frame), error: Number(b.dataset.errorCm) })));
  assert.equal(listed.length, Math.min(10, compare.frames));
  for (const [i, l] of listed.entries()) {
    const w = compare.worst_frames[i];
    // The same frame, unless two frames' errors are within float noise of each other.
    assert.ok(l.frame === w.database_frame || close(l.error, w.error_cm),
      `worst #${i + 1}: frame ${l.frame}, lmm compare ${w.database_frame}`);
    assert.ok(close(l.error, perFrame.get(l.frame).error_cm));
  }
  await page.locator('#scrub').fill('0');
  await page.click('#worst-list li:nth-child(3) button');
  assert.equal(await view(() => window.lmmView.frame), listed[2].frame);
  await page.click('#worst-list li:first-child button');
  assert.equal(await view(() => window.lmmView.frame), compare.worst_frames[0].database_frame);
  assertShown(await page.textContent('#frame-error'), compare.worst_frames[0].error_cm, 'worst frame');
});

test('play advances at the fps, pause stops; overlay and side by side toggle', async () => {
  const start = await view(() => window.lmmView.frame);
  await page.click('#play');
  await page.waitForTimeout(600);
  await page.click('#play');
  const moved = ((await view(() => window.lmmView.frame)) - start + compare.frames) % compare.frames;
  assert.ok(moved > 5 && moved < 0.6 * 60 * 3, `played ${moved} frames in 0.6 s at 60 fps`);
  const stopped = await view(() => window.lmmView.frame);
  await page.waitForTimeout(200);
  assert.equal(await view(() => window.lmmView.frame), stopped);
  await page.click('#mode-overlay');
  assert.equal(await view(() => window.lmmView.mode), 'overlay');
  await page.click('#mode-side');
  assert.equal(await view(() => window.lmmView.mode), 'side');
});

test('a pair picked with the file input loads (either order)', async () => {
  const loads = await view(() => window.lmmView.loads);
  await page.setInputFiles('#file-input', [RAW, MODEL]);
  await page.waitForFunction((n) => (window.lmmView.ready && window.lmmView.loads > n) || window.lmmView.error, loads,
    { timeout: 120000 });
  assert.equal(await view(() => window.lmmView.error), null);
  assert.equal(await view(() => window.lmmView.modelName), 'model.lmm');
  const errors = await view(() => window.lmmView.errors);
  assert.ok(close(errors[compare.worst_frames[0].database_frame], compare.worst_frames[0].error_cm));
});

test('the screenshot of the worst frame shows both skeletons', async () => {
  await page.click('#worst-list li:first-child button');
  await page.waitForTimeout(100);  // one animation frame draws the pose
  mkdirSync(dirname(SCREENSHOT), { recursive: true });
  await page.screenshot({ path: SCREENSHOT });
  const box = await page.locator('#viewport').boundingBox();
  const png = PNG.sync.read(readFileSync(SCREENSHOT));
  // Count the 3D view's pixels by hue: the original's blue (ORIGINAL_HSL, 210 degrees) and the
  // reconstruction's error ramp (0 to 120 degrees), each on its side of the view.
  const count = { original: [0, 0], recon: [0, 0] }, colours = new Set();
  for (let y = Math.ceil(box.y); y < Math.floor(box.y + box.height); ++y) {
    for (let x = Math.ceil(box.x); x < Math.floor(box.x + box.width); ++x) {
      const i = 4 * (y * png.width + x);
      const [r, g, b] = [png.data[i], png.data[i + 1], png.data[i + 2]];
      colours.add((r << 16) | (g << 8) | b);
      const { h, s, v } = hsv(r, g, b);
      if (s < 0.45 || v < 0.25) continue;
      const side = x < box.x + box.width / 2 ? 0 : 1;
      if (h >= 195 && h <= 230) count.original[side]++;
      else if (h <= 130) count.recon[side]++;
    }
  }
  console.log(`# screenshot ${SCREENSHOT}: ${colours.size} colours; original pixels left/right ${count.original}, ` +
    `reconstruction ${count.recon}`);
  assert.ok(colours.size > 200, `the view is nearly blank (${colours.size} colours)`);
  assert.ok(count.original[0] > 2000 && count.original[0] > 20 * count.original[1],
    `the original (blue, left): ${count.original}`);
  assert.ok(count.recon[1] > 2000 && count.recon[1] > 20 * count.recon[0],
    `the reconstruction (by error, right): ${count.recon}`);
  assert.deepEqual(problems, []);
});

test('a missing model file is an error that names it and ./run demo', async () => {
  await assert.rejects(startServer({ root: PAGE, model: join(WORK, 'nope.lmm'), raw: RAW, port: 0 }),
    (e) => e.message.includes(join(WORK, 'nope.lmm')) && e.message.includes('./run demo'));
  const r = spawnSync(join(ROOT, 'run'), ['view', '--model', join(WORK, 'nope.lmm'), '--no-open'],
    { encoding: 'utf8' });
  assert.notEqual(r.status, 0);
  assert.match(r.stderr, /nope\.lmm/);
  assert.match(r.stderr, /\.\/run demo/);
});

function hsv(r, g, b) {
  const max = Math.max(r, g, b), min = Math.min(r, g, b), d = max - min;
  let h = 0;
  if (d > 0) {
    if (max === r) h = (60 * ((g - b) / d) + 360) % 360;
    else if (max === g) h = 60 * ((b - r) / d) + 120;
    else h = 60 * ((r - g) / d) + 240;
  }
  return { h, s: max ? d / max : 0, v: max / 255 };
}
