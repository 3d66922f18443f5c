// Bundles the viewer with esbuild (three.js included, so the page needs no network) into
// OUT (default $LMM_BUILD_DIR/view, else build/view), copies index.html and style.css there, and
// the WASM runtime's modules (build-wasm/wasm/*: lmm.mjs and the .mjs/.wasm it imports) into
// OUT/wasm/, which the page imports at run time.
//
//   node view/build.mjs [--out DIR] [--wasm DIR]
import { copyFileSync, existsSync, mkdirSync, readdirSync, rmSync, statSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';
import * as esbuild from 'esbuild';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..');
const build = process.env.LMM_BUILD_DIR || join(root, 'build');

export async function buildView({ out = join(build, 'view'), wasm = join(`${build}-wasm`, 'wasm') } = {}) {
  if (!existsSync(join(wasm, 'lmm.mjs')))
    throw new Error(`no WASM runtime in ${wasm} (lmm.mjs): build it with ./run cross wasm, or give --wasm DIR`);
  mkdirSync(out, { recursive: true });
  await esbuild.build({
    entryPoints: [join(here, 'src', 'main.js')],
    outfile: join(out, 'main.js'),
    bundle: true,
    format: 'esm',
    target: 'es2022',
    minify: true,
    sourcemap: true,
    logLevel: 'warning',
  });
  for (const f of ['index.html', 'style.css']) copyFileSync(join(here, f), join(out, f));
  rmSync(join(out, 'wasm'), { recursive: true, force: true });
  mkdirSync(join(out, 'wasm'));
  for (const f of readdirSync(wasm))
    if (statSync(join(wasm, f)).isFile()) copyFileSync(join(wasm, f), join(out, 'wasm', f));
  return out;
}

if (process.argv[1] && resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  const { values } = parseArgs({
    options: { out: { type: 'string' }, wasm: { type: 'string' }, help: { type: 'boolean', short: 'h' } },
  });
  if (values.help) {
    console.log('usage: node view/build.mjs [--out DIR] [--wasm DIR]\n' +
      `  --out DIR   where the page goes (default ${join(build, 'view')})\n` +
      `  --wasm DIR  the WASM runtime's modules (default ${join(`${build}-wasm`, 'wasm')})`);
    process.exit(0);
  }
  try {
    const out = await buildView({ out: values.out && resolve(values.out), wasm: values.wasm && resolve(values.wasm) });
    console.log(`view: bundled into ${out}`);
  } catch (e) {
    console.error(`view build: ${e.message}`);
    process.exit(1);
  }
}
