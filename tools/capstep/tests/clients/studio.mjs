// The real app: the published Foxglove Studio bundle (npm
// @foxglove/studio-base 1.48.0, unmodified: its webpack UMD build
// assets/index.js with react 17 from npm) on a local page, driven by headless
// Chromium (Debian's chromium-headless-shell, through puppeteer-core). The
// app opens LOG through its own remote-file data source
// (`?ds=remote-file&ds.url=...`), which reads the file with HTTP range
// requests; this script serves both, answering Range with 206.
//
//   node studio.mjs LOG.mcap [CHROMIUM=/usr/bin/chromium-headless-shell]
//
// Passes when the app lists every channel of the log in its Topics list and
// reports no problem (its "Problems" tab has no count and says there are
// none), with every range request answered. Prints one JSON summary; exit 1
// otherwise, with a screenshot next to LOG (LOG.studio.png) either way.
import { createReadStream, existsSync, readFileSync, statSync } from "node:fs";
import { createServer } from "node:http";
import { dirname, extname, join, resolve } from "node:path";
import { fileURLToPath } from "node:url";

import puppeteer from "puppeteer-core";

const here = dirname(fileURLToPath(import.meta.url));
const logPath = resolve(process.argv[2] ?? "");
const chromium = process.argv[3] ?? "/usr/bin/chromium-headless-shell";
const TIMEOUT_MS = 240_000;
const SETTLE_MS = 8_000;
if (!existsSync(logPath)) {
  console.error(`usage: node studio.mjs LOG.mcap [CHROMIUM]; no such file ${logPath}`);
  process.exit(2);
}

const modules = join(here, "node_modules");
const routes = {
  "/react.js": join(modules, "react/umd/react.production.min.js"),
  "/react-dom.js": join(modules, "react-dom/umd/react-dom.production.min.js"),
  "/log.mcap": logPath,
};
const types = {
  ".js": "text/javascript",
  ".wasm": "application/wasm",
  ".png": "image/png",
  ".ttf": "font/ttf",
  ".html": "text/html",
  ".mcap": "application/octet-stream",
};

// The page: react 17 as the globals the UMD bundle asks for, the bundle, then
// the app with the remote-file data source only, in-memory settings and
// layouts, and no extensions.
const PAGE = `<!doctype html>
<html><head><meta charset="utf-8"><title>capstep log in Foxglove Studio 1.48</title>
<style>html, body, #root { height: 100%; margin: 0; }</style></head>
<body><div id="root"></div>
<script src="/react.js"></script>
<script src="/react-dom.js"></script>
<script>window.react = window.React; window["react-dom"] = window.ReactDOM;</script>
<script src="/studio/assets/index.js"></script>
<script>
(async () => {
  const values = new Map();
  const listeners = new Map();
  const appConfiguration = {
    get: (k) => values.get(k),
    set: async (k, v) => { values.set(k, v); for (const cb of listeners.get(k) ?? []) cb(v); },
    addChangeListener: (k, cb) => listeners.set(k, [...(listeners.get(k) ?? []), cb]),
    removeChangeListener: (k, cb) => listeners.set(k, (listeners.get(k) ?? []).filter((x) => x !== cb)),
  };
  const layouts = new Map();
  const layoutStorage = {
    list: async (ns) => [...(layouts.get(ns) ?? new Map()).values()],
    get: async (ns, id) => (layouts.get(ns) ?? new Map()).get(id),
    put: async (ns, layout) => {
      if (!layouts.has(ns)) layouts.set(ns, new Map());
      layouts.get(ns).set(layout.id, layout);
      return layout;
    },
    delete: async (ns, id) => { (layouts.get(ns) ?? new Map()).delete(id); },
    importLayouts: async () => {},
  };
  try {
    await window.initI18n();
    const app = React.createElement(window.App, {
      deepLinks: [window.location.href],
      appConfiguration,
      dataSources: [new window.RemoteDataSourceFactory()],
      layoutStorage,
      extensionLoaders: [],
      enableLaunchPreferenceScreen: false,
      enableGlobalCss: true,
    });
    ReactDOM.render(app, document.getElementById("root"));
    window.__capstepRendered = true;
  } catch (e) {
    window.__capstepError = String(e && e.stack || e);
  }
})();
</script></body></html>`;

const requests = { total: 0, range: 0, bad: 0 };
const server = createServer((req, res) => {
  const url = new URL(req.url, "http://x");
  let file = routes[url.pathname];
  if (url.pathname === "/") {
    res.writeHead(200, { "content-type": "text/html" });
    res.end(PAGE);
    return;
  }
  if (!file && url.pathname.startsWith("/studio/")) {
    const rel = url.pathname.slice("/studio/".length);
    if (!rel.includes("..")) file = join(modules, "@foxglove/studio-base", rel);
  }
  if (!file || !existsSync(file)) {
    res.writeHead(404);
    res.end();
    return;
  }
  const size = statSync(file).size;
  const headers = {
    "content-type": types[extname(file)] ?? "application/octet-stream",
    "accept-ranges": "bytes",
    "access-control-allow-origin": "*",
  };
  if (file === logPath) requests.total += 1;
  const range = req.headers.range;
  if (range) {
    const m = /^bytes=(\d*)-(\d*)$/.exec(range);
    let start = m && m[1] !== "" ? Number(m[1]) : NaN;
    let end = m && m[2] !== "" ? Number(m[2]) : size - 1;
    if (m && m[1] === "" && m[2] !== "") {
      start = Math.max(0, size - Number(m[2]));
      end = size - 1;
    }
    if (!m || !(start <= end) || start >= size) {
      requests.bad += 1;
      res.writeHead(416, { ...headers, "content-range": `bytes */${size}` });
      res.end();
      return;
    }
    end = Math.min(end, size - 1);
    if (file === logPath) requests.range += 1;
    res.writeHead(206, {
      ...headers,
      "content-range": `bytes ${start}-${end}/${size}`,
      "content-length": end - start + 1,
    });
    if (req.method === "HEAD") return res.end();
    createReadStream(file, { start, end }).pipe(res);
    return;
  }
  res.writeHead(200, { ...headers, "content-length": size });
  if (req.method === "HEAD") return res.end();
  createReadStream(file).pipe(res);
});
await new Promise((r) => server.listen(0, "127.0.0.1", r));
const port = server.address().port;
const origin = `http://127.0.0.1:${port}`;

// The channels the app must list: the log's own summary, read here with
// the same third-party library (@mcap/core).
const { McapIndexedReader } = await import("@mcap/core");
const { loadDecompressHandlers } = await import("@mcap/support");
const bytes = readFileSync(logPath);
const mcap = await McapIndexedReader.Initialize({
  readable: {
    size: async () => BigInt(bytes.length),
    read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
  },
  decompressHandlers: await loadDecompressHandlers(),
});
const topics = [...new Set([...mcap.channelsById.values()].map((c) => c.topic))].sort();

const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: "shell",
  args: [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--window-size=1600,1000",
  ],
  defaultViewport: { width: 1600, height: 1000 },
  protocolTimeout: TIMEOUT_MS,
});
const summary = { app: "@foxglove/studio-base 1.48.0", chromium: await browser.version(), topics_expected: topics };
const consoleErrors = [];
let ok = false;
const page = await browser.newPage();
try {
  page.on("console", (m) => {
    if (m.type() === "error") consoleErrors.push(m.text().slice(0, 300));
  });
  page.on("pageerror", (e) => consoleErrors.push(`pageerror: ${String(e).slice(0, 300)}`));
  const dsUrl = encodeURIComponent(`${origin}/log.mcap`);
  await page.goto(`${origin}/?ds=remote-file&ds.url=${dsUrl}`, { waitUntil: "load", timeout: TIMEOUT_MS });
  // Wait until the topic list shows every channel (or the app reports a problem).
  const deadline = Date.now() + TIMEOUT_MS;
  let state;
  let settled;
  for (;;) {
    state = await page.evaluate((expected) => {
      const text = document.body.innerText;
      const fatal = window.__capstepError;
      const listed = expected.filter((t) => text.includes(t));
      // The "Problems" tab: its label is followed by a count when there are any.
      const tabs = [...document.querySelectorAll('[role="tab"]')].map((t) => t.innerText.trim());
      return { listed, tabs, fatal, rendered: window.__capstepRendered === true };
    }, topics);
    const problemsTab = state.tabs.find((t) => t.startsWith("Problems"));
    if (state.fatal) break;
    if (problemsTab && problemsTab !== "Problems") break; // a count
    if (state.listed.length === topics.length && problemsTab) {
      // Listed: give the player time to read the first messages (where a
      // bad chunk or a schema it cannot parse shows up), then look again.
      settled = settled ?? Date.now() + SETTLE_MS;
      if (Date.now() > settled) break;
    }
    if (Date.now() > deadline) break;
    await new Promise((r) => setTimeout(r, 1000));
  }
  // Look at the Problems tab itself.
  let problemsText = null;
  const tab = (await page.$$('[role="tab"]')).at(-1);
  if (tab) {
    await tab.click();
    await new Promise((r) => setTimeout(r, 1000));
    problemsText = await page.evaluate(() => {
      const panel = document.querySelector('[role="tab"][aria-selected="true"]');
      return panel ? document.body.innerText.split("Problems").slice(1).join("Problems").slice(0, 600) : null;
    });
  }
  const problemsTab = state.tabs.find((t) => t.startsWith("Problems"));
  summary.listed = state.listed.length;
  summary.missing = topics.filter((t) => !state.listed.includes(t));
  summary.tabs = state.tabs;
  summary.problems_text = problemsText;
  summary.fatal = state.fatal ?? null;
  summary.requests = requests;
  ok =
    !state.fatal &&
    state.listed.length === topics.length &&
    problemsTab === "Problems" &&
    /no problems/i.test(problemsText ?? "") &&
    requests.range > 0 &&
    requests.bad === 0;
} catch (e) {
  summary.exception = String(e);
} finally {
  summary.console_errors = consoleErrors.slice(0, 10);
  try {
    await page.screenshot({ path: `${logPath}.studio.png` });
    summary.screenshot = `${logPath}.studio.png`;
  } catch {}
  await browser.close();
  server.close();
}
summary.ok = ok;
console.log(JSON.stringify(summary, null, 1));
process.exit(ok ? 0 : 1);
