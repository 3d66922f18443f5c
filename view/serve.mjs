// A small static server for the bundled viewer (view/build.mjs's output) on 127.0.0.1, plus the
// model + raw pair at fixed URLs (/model.lmm, /raw.lmm, described by /pair.json), so the page
// loads a pair with no network and no file picking. .wasm goes out as application/wasm, which
// WebAssembly.instantiateStreaming requires.
//
//   node view/serve.mjs --root DIR --model model.lmm --raw raw.lmm [--port 8765]
import { createReadStream, existsSync, statSync } from 'node:fs';
import { createServer } from 'node:http';
import { extname, join, normalize, relative, resolve, sep } from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';

const TYPES = {
  '.html': 'text/html; charset=utf-8',
  '.js': 'text/javascript; charset=utf-8',
  '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8',
  '.json': 'application/json',
  '.map': 'application/json',
  '.wasm': 'application/wasm',
  '.png': 'image/png',
  '.lmm': 'application/octet-stream',
};

// The error for a pair file that is not there: names it, and says where the default pair comes from.
export function missingFile(what, path) {
  return `no ${what} file ${path}: ./run demo writes build/demo/model.lmm and build/demo/raw.lmm ` +
    '(or give another pair with --model and --raw)';
}

// Starts serving; resolves to { server, url } once listening (port 0: any free port), rejects
// with missingFile's message when a pair file is not there.
export async function startServer({ root, model, raw, port = 8765, host = '127.0.0.1' }) {
  root = resolve(root);
  if (!existsSync(join(root, 'index.html')))
    throw new Error(`no ${join(root, 'index.html')}: bundle the page first (node view/build.mjs)`);
  const files = { model: resolve(model), raw: resolve(raw) };
  for (const [what, path] of Object.entries(files))
    if (!existsSync(path) || !statSync(path).isFile()) throw new Error(missingFile(what, path));
  const pair = JSON.stringify({
    model: { url: 'model.lmm', name: shortName(files.model) },
    raw: { url: 'raw.lmm', name: shortName(files.raw) },
  });

  const server = createServer((req, res) => {
    const path = decodeURIComponent(new URL(req.url, 'http://localhost').pathname);
    if (req.method !== 'GET' && req.method !== 'HEAD') return send(res, 405, 'GET only');
    if (path === '/pair.json') return send(res, 200, pair, TYPES['.json']);
    if (path === '/model.lmm' || path === '/raw.lmm') {
      const file = files[path.slice(1, -4)];
      if (!existsSync(file)) return send(res, 404, missingFile(path.slice(1, -4), file));
      return sendFile(res, file);
    }
    const file = normalize(join(root, path === '/' ? 'index.html' : path));
    if (file !== root && !file.startsWith(root + sep)) return send(res, 403, 'outside the page');
    if (!existsSync(file) || !statSync(file).isFile()) return send(res, 404, `not found: ${path}`);
    sendFile(res, file);
  });
  return new Promise((resolvePromise, reject) => {
    server.once('error', reject);
    server.listen(port, host, () => {
      const { port: actual } = server.address();
      resolvePromise({ server, url: `http://${host}:${actual}/` });
    });
  });
}

function shortName(path) {
  const r = relative(process.cwd(), path);
  return r && !r.startsWith('..') ? r : path;
}

function send(res, status, body, type = 'text/plain; charset=utf-8') {
  res.writeHead(status, { 'content-type': type, 'cache-control': 'no-store' });
  res.end(body);
}

function sendFile(res, file) {
  res.writeHead(200, {
    'content-type': TYPES[extname(file)] || 'application/octet-stream',
    'content-length': statSync(file).size,
    'cache-control': 'no-store',
  });
  createReadStream(file).pipe(res);
}

if (process.argv[1] && resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  const { values } = parseArgs({
    options: {
      root: { type: 'string' }, model: { type: 'string' }, raw: { type: 'string' },
      port: { type: 'string', default: '8765' }, help: { type: 'boolean', short: 'h' },
    },
  });
  if (values.help || !values.root || !values.model || !values.raw) {
    console.log('usage: node view/serve.mjs --root DIR --model model.lmm --raw raw.lmm [--port 8765]');
    process.exit(values.help ? 0 : 2);
  }
  const port = Number(values.port);
  if (!Number.isInteger(port) || port < 0 || port > 65535) {
    console.error(`view: --port takes a port number, not '${values.port}'`);
    process.exit(2);
  }
  try {
    const { url } = await startServer({ ...values, port });
    console.log(`view: ${url}  (model ${values.model}, raw ${values.raw}; Ctrl-C stops)`);
  } catch (e) {
    console.error(`view: ${e.code === 'EADDRINUSE' ? `port ${port} is in use (--port P)` : e.message}`);
    process.exit(1);
  }
}
