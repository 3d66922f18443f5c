// Prepended to the module's ES6 output (--extern-pre-js). Emscripten 3.1.6 writes `require` and
// `__dirname` in its node code, which an ES module does not have: define both on node only (in a
// browser this awaits nothing and loads nothing).
const lmmOnNode =
  typeof process == "object" && typeof process.versions == "object" && typeof process.versions.node == "string";
const require = lmmOnNode ? (await import("module")).createRequire(import.meta.url) : undefined;
const __dirname = lmmOnNode ? require("path").dirname(require("url").fileURLToPath(import.meta.url)) : "";
