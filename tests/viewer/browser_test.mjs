// The viewer in a real browser against the real server: Debian's chromium (software WebGL through
// SwiftShader) driven by playwright-core. Starts `terrain-lod serve` on a free port with a temp
// data dir, uploads samples/blanca.asc, and then checks what a user would see, in ways that fail
// when the tiles are wrong (see /work/shared/reference/browser-testing.md for the traps):
//   - every request not to the server is blocked and counted: must be 0;
//   - tiles are drawn: several consecutive frames with tilesLoaded, real (not placeholder) tiles
//     rendered, and canvas pixels that are not background;
//   - heights sampled in the page (sampleTerrainMostDetailed) at raster posts match the values
//     read from the .asc file here, within the error the server claims for that level;
//   - every tile response is 200, no terrainProvider.errorEvent, no console error and no
//     "An error occurred" log at any level, no page error;
//   - a box drawn with the page's own tool (button, then two clicks on the canvas) POSTs a
//     refinement; afterwards tiles of the new version and of deeper levels are requested and drawn,
//     heights inside the box match the file within the refinement's max_error, pixels in the box
//     change, and the "before" toggle shows the old tiles again (same heights as before).
// Screenshots (before/after) go to --out; with --docs DIR they are also copied there.
//
// usage: node browser_test.mjs --server BIN --viewer DIR --samples DIR --out DIR [--docs DIR] [--slow N]
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const t0 = Date.now();
const arg = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : fallback;
};
const serverBin = arg('server');
const viewerDir = arg('viewer');
const samplesDir = arg('samples');
const outDir = arg('out', path.join(os.tmpdir(), 'terrain-lod-viewer-test'));
const docsDir = arg('docs');
const slow = Number(arg('slow', '1'));  // timeout multiplier (sanitizer builds)
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
const CHROMIUM_ARGS = ['--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run'];

let failures = 0;
const timings = {};
function check(ok, what, detail = '') {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? `: ${detail}` : ''}`);
  if (!ok) failures++;
  return ok;
}
function fatal(message) {
  console.error(`FAIL ${message}`);
  process.exit(1);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const lap = (name, since) => { timings[name] = +((Date.now() - since) / 1000).toFixed(2); };

// --- set-up the test cannot do without: a missing piece is a failure, never a skip ---
if (!serverBin || !viewerDir || !samplesDir) fatal('usage: --server BIN --viewer DIR --samples DIR --out DIR');
if (!fs.existsSync(chromiumPath)) fatal(`no chromium at ${chromiumPath}: scripts/install-deps.sh installs Debian's chromium`);
const requireViewer = createRequire(path.join(path.resolve(viewerDir), 'package.json'));
let chromium;
try {
  ({ chromium } = requireViewer('playwright-core'));
} catch (e) {
  fatal(`playwright-core is not installed in ${viewerDir}/node_modules: run scripts/viewer-deps.sh (${e.message})`);
}
if (!fs.existsSync(path.join(viewerDir, 'node_modules/cesium/Build/Cesium/Cesium.js')))
  fatal(`CesiumJS is not installed in ${viewerDir}/node_modules: run scripts/viewer-deps.sh`);
fs.mkdirSync(outDir, { recursive: true });

// --- the data, read here independently of the server: ESRI ASCII grid, posts at cell centres ---
function readAsc(file) {
  const tokens = fs.readFileSync(file, 'utf8').split(/\s+/).filter(Boolean);
  const h = {};
  let i = 0;
  while (/^[a-z_]+$/i.test(tokens[i])) { h[tokens[i].toLowerCase()] = Number(tokens[i + 1]); i += 2; }
  const values = tokens.slice(i).map(Number);
  if (values.length !== h.ncols * h.nrows) fatal(`${file}: ${values.length} values for ${h.ncols} x ${h.nrows}`);
  return {
    ...h,
    // Post (row from the north, col from the west): its lon, lat and height.
    post(row, col) {
      return { lon: h.xllcorner + (col + 0.5) * h.cellsize, lat: h.yllcorner + (h.nrows - row - 0.5) * h.cellsize,
        height: values[row * h.ncols + col], row, col };
    },
    highest() {
      let best = 0;
      for (let k = 1; k < values.length; k++) if (values[k] > values[best]) best = k;
      return this.post(Math.floor(best / h.ncols), best % h.ncols);
    },
  };
}
const grid = readAsc(path.join(samplesDir, 'blanca.asc'));
const peak = grid.highest();  // Blanca Peak, where a coarse level errs the most
// Refinement box: 12 posts either side of the peak. Sample posts: the peak and a fixed spread inside.
const half = 12 * grid.cellsize;
const box = [peak.lon - half, peak.lat - half, peak.lon + half, peak.lat + half];
const samplePosts = [peak];
for (const [dr, dc] of [[-8, -8], [-8, 7], [6, -5], [5, 9], [0, -10], [3, 2]]) samplePosts.push(grid.post(peak.row + dr, peak.col + dc));

// --- the server ---
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'terrain-viewer-'));
const serverLog = fs.openSync(path.join(outDir, 'server.log'), 'w');
const server = spawn(serverBin, ['serve', '--data', path.join(work, 'data'), '--port', '0', '--viewer', viewerDir,
  '--idle-timeout', '2'], { stdio: ['ignore', 'pipe', serverLog] });
let browserContext, page;
const serverExit = new Promise((resolve) => server.on('exit', (code, signal) => resolve(signal || code)));
async function cleanup() {
  if (browserContext) await browserContext.close().catch(() => {});
  server.kill('SIGTERM');
  const how = await Promise.race([serverExit, sleep(30000 * slow).then(() => 'still running')]);
  fs.rmSync(work, { recursive: true, force: true });
  return how;
}
let aborting = false;
async function abort(message) {
  if (aborting) return;  // once: a failure while stopping must not start another stop
  aborting = true;
  console.error(`FAIL ${message} (stopping here; artifacts in ${outDir})`);
  await page?.screenshot({ path: path.join(outDir, 'viewer-failed.png') }).catch(() => {});
  await cleanup();
  process.exit(1);
}
process.on('uncaughtException', (e) => abort(e.stack || String(e)));
for (const signal of ['SIGINT', 'SIGTERM']) process.on(signal, () => abort(`stopped by ${signal}`));
// Under ctest's own timeout (tests/viewer/CMakeLists.txt), so the server is never left behind.
setTimeout(() => abort('the whole test took over its time limit'), 280000 * slow).unref();

const base = await new Promise((resolve, reject) => {
  let out = '';
  const timer = setTimeout(() => reject(new Error('server did not print its port in 30 s')), 30000 * slow);
  server.stdout.on('data', (d) => {
    out += d;
    const line = out.split('\n').find((l) => l.includes('"port"'));
    if (line) { clearTimeout(timer); resolve(`http://127.0.0.1:${JSON.parse(line).port}`); }
  });
  server.on('exit', (code) => reject(new Error(`server exited with ${code} (see ${outDir}/server.log)`)));
});
console.log(`server ${base}, artifacts in ${outDir}`);

async function json(url, init) {
  const r = await fetch(base + url, init);
  return { status: r.status, body: await r.json().catch(() => null) };
}
let t = Date.now();
const up = await json('/v1/terrains?format=raster&crs=EPSG:4326&name=blanca',
  { method: 'POST', body: fs.readFileSync(path.join(samplesDir, 'blanca.asc')) });
if (!check(up.status === 202, 'upload samples/blanca.asc', `HTTP ${up.status}`)) fatal(JSON.stringify(up.body));
let job;
for (const until = Date.now() + 300000 * slow; Date.now() < until; await sleep(250)) {
  job = (await json(up.body.job)).body;
  if (job.state === 'done' || job.state === 'failed' || job.state === 'cancelled') break;
}
if (!check(job.state === 'done', 'build job done', JSON.stringify(job.error || job.state))) fatal('no terrain to view');
lap('build_s', t);
const record = (await json(`/v1/terrains/${up.body.id}`)).body;
const maxZoom = record.levels.max_zoom;
const deepest = record.details.levels.find((l) => l.z === maxZoom).measured_error_m;

// --- the browser ---
t = Date.now();
const userDataDir = fs.mkdtempSync(path.join(work, 'chromium-'));
browserContext = await chromium.launchPersistentContext(userDataDir, {
  executablePath: chromiumPath, headless: true, args: CHROMIUM_ARGS, viewport: { width: 1280, height: 720 },
});
const blocked = [];
await browserContext.route('**/*', (route) => {
  const url = route.request().url();
  if (url.startsWith(`${base}/`)) return route.continue();
  blocked.push(url);
  return route.abort('blockedbyclient');
});
page = browserContext.pages()[0] || await browserContext.newPage();
const consoleProblems = [];
const tiles = [];  // every tile response: url, status, when
let phase = 'before';
page.on('console', (m) => {
  const text = m.text();
  if (m.type() === 'error' || /An error occurred|Failed to obtain|RangeError|DeveloperError/i.test(text))
    consoleProblems.push(`${m.type()}: ${text}`);
});
page.on('pageerror', (e) => consoleProblems.push(`pageerror: ${e.message}`));
page.on('requestfailed', (r) => { if (!blocked.includes(r.url())) consoleProblems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`); });
page.on('response', (r) => {
  const m = r.url().match(/\/(\d+)\/(\d+)\/(\d+)\.terrain\?v=([\d.]+)/);
  if (m) tiles.push({ url: r.url(), status: r.status(), z: Number(m[1]), version: m[4], phase });
});

// GET / redirects to the viewer, which picks the only ready terrain.
const nav = await page.goto(`${base}/`, { waitUntil: 'load', timeout: 60000 * slow });
check(nav.ok() && new URL(page.url()).pathname === '/viewer/', 'GET / opens the viewer', page.url());
await page.evaluate(() => window.terrainViewer.ready);
check(await page.evaluate(() => window.terrainViewer.state.terrain.id) === up.body.id, 'the terrain picker chose the uploaded terrain');
lap('page_load_s', t);

// Resolves once `frames` consecutive frames had tilesLoaded and only real tiles rendered; fails
// on a tile error or after `ms` (sampleTerrainMostDetailed and loading can hang on broken tiles).
async function waitDrawn(label, frames = 8, ms = 120000) {
  const t1 = Date.now();
  const r = await page.evaluate(({ frames, ms }) => new Promise((resolve) => {
    const tv = window.terrainViewer;
    let run = 0;
    const timer = setTimeout(() => { off(); resolve({ ok: false, why: 'timeout', stats: tv.updateStats() }); }, ms);
    const off = tv.viewer.scene.postRender.addEventListener(() => {
      const s = tv.updateStats();
      if (tv.state.errors.length) { clearTimeout(timer); off(); return resolve({ ok: false, why: tv.state.errors.join('; '), stats: s }); }
      run = s.tilesLoaded && s.rendered > 0 && s.fill === 0 ? run + 1 : 0;
      if (run >= frames) { clearTimeout(timer); off(); resolve({ ok: true, stats: s }); }
    });
  }), { frames, ms: ms * slow });
  lap(`${label}_drawn_s`, t1);
  const ok = check(r.ok && r.stats.maxLevel >= 0, `${label}: tiles drawn (${frames} frames with tilesLoaded)`,
    `${r.why || ''} ${r.stats.rendered} tiles, server levels ${r.stats.levels.map((l) => l.z).join(',')}, ${r.stats.triangles} triangles`);
  // Nothing after this can be judged on an undrawn view (and each step would wait for its timeout).
  if (!ok) await abort(`${label}: the view is not drawn`);
  return r.stats;
}

// Canvas pixels: the fraction that is not the (black) background, how many distinct colours, and
// how many pixels inside the window rectangle `rect` differ from the last call's (kept in the
// page: only counts cross over).
async function pixels(rect) {
  return page.evaluate((rect) => {
    const src = window.terrainViewer.viewer.canvas;
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let lit = 0;
    const colours = new Set();
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] + d[i + 1] + d[i + 2] > 24) lit++;
      colours.add((d[i] >> 3) << 10 | (d[i + 1] >> 3) << 5 | (d[i + 2] >> 3));
    }
    const sx = c.width / src.clientWidth;
    const x0 = Math.max(0, Math.round(rect.x * sx)), y0 = Math.max(0, Math.round(rect.y * sx));
    const x1 = Math.min(c.width, Math.round((rect.x + rect.w) * sx)), y1 = Math.min(c.height, Math.round((rect.y + rect.h) * sx));
    const box = x1 > x0 && y1 > y0 ? g.getImageData(x0, y0, x1 - x0, y1 - y0).data : new Uint8ClampedArray(0);
    const last = window.lastBoxPixels;
    let changed = 0;
    if (last && last.length === box.length)
      for (let i = 0; i < box.length; i += 4)
        if (Math.abs(box[i] - last[i]) + Math.abs(box[i + 1] - last[i + 1]) + Math.abs(box[i + 2] - last[i + 2]) > 30) changed++;
    window.lastBoxPixels = box;
    return { fraction: lit / (d.length / 4), colours: colours.size, boxPixels: box.length / 4, changed };
  }, rect);
}

// Heights the page samples at the posts, with the tile level each came from.
async function sampleHeights(posts) {
  return page.evaluate(async ({ posts, ms }) => {
    const tv = window.terrainViewer;
    const cartos = posts.map((p) => Cesium.Cartographic.fromDegrees(p.lon, p.lat));
    const sampled = Cesium.sampleTerrainMostDetailed(tv.viewer.terrainProvider, cartos, true);
    const timeout = new Promise((_, reject) => setTimeout(() => reject(new Error('sampleTerrainMostDetailed timed out')), ms));
    const out = await Promise.race([sampled, timeout]);
    return out.map((c) => c.height);
  }, { posts, ms: 60000 * slow });
}
function checkHeights(label, posts, heights, tolerance) {
  let worst = 0;
  posts.forEach((p, i) => { worst = Math.max(worst, Math.abs(heights[i] - p.height)); });
  check(heights.every((h) => Number.isFinite(h)) && worst <= tolerance,
    `${label}: sampled heights within ${tolerance.toFixed(2)} m of blanca.asc at ${posts.length} posts`,
    `worst ${worst.toFixed(3)} m; peak ${heights[0].toFixed(2)} m vs ${posts[0].height} m in the file`);
}

// The box's corners in window pixels, at the height of the drawn terrain.
async function boxOnScreen() {
  return page.evaluate((box) => {
    const { viewer } = window.terrainViewer;
    const at = (lon, lat) => {
      const c = Cesium.Cartographic.fromDegrees(lon, lat);
      c.height = viewer.scene.globe.getHeight(c) ?? 0;
      return Cesium.SceneTransforms.worldToWindowCoordinates(viewer.scene, Cesium.Cartographic.toCartesian(c));
    };
    const corners = [at(box[0], box[1]), at(box[2], box[3]), at(box[0], box[3]), at(box[2], box[1])];
    const xs = corners.map((c) => c.x), ys = corners.map((c) => c.y);
    return { sw: corners[0], ne: corners[1],
      rect: { x: Math.min(...xs), y: Math.min(...ys), w: Math.max(...xs) - Math.min(...xs), h: Math.max(...ys) - Math.min(...ys) } };
  }, box);
}

// Screenshots of the shaded view and of the wireframe (the UI's own checkbox), into --out.
async function screenshots(name) {
  await page.screenshot({ path: path.join(outDir, `viewer-${name}.png`) });
  await page.click('#wireframe');
  await waitDrawn(`${name}-wireframe`, 3);
  await page.screenshot({ path: path.join(outDir, `viewer-${name}-wireframe.png`) });
  await page.click('#wireframe');
}

// --- before the refinement: the box fills the middle of the view, close enough for the deepest levels ---
await page.evaluate((view) => window.terrainViewer.flyToBox(view, -60), box.map((v, i) => v + (i < 2 ? -0.4 : 0.4) * half));
const before = await waitDrawn('before');
check(before.maxLevel === maxZoom, `before: the deepest level drawn from the server is the build's max zoom ${maxZoom}`, `got ${before.maxLevel}`);
const screen = await boxOnScreen();
// The corners the test clicks must be on the globe's canvas, not under the panel or off screen.
const onCanvas = await page.evaluate((pts) => pts.map((p) => document.elementFromPoint(p.x, p.y)?.tagName), [screen.sw, screen.ne]);
check(onCanvas.every((tag) => tag === 'CANVAS'), 'the box corners are on the canvas',
  `${JSON.stringify([screen.sw, screen.ne])} -> ${onCanvas.join(',')}`);
const px0 = await pixels(screen.rect);
// The view lies inside the data: any background pixel is a hole in the drawn terrain.
check(px0.fraction > 0.995 && px0.colours > 20, 'before: the canvas is all shaded terrain, no holes',
  `${(px0.fraction * 100).toFixed(2)} % terrain pixels, ${px0.colours} colours`);
t = Date.now();
const h0 = await sampleHeights(samplePosts);
lap('sample_before_s', t);
checkHeights('before', samplePosts, h0, deepest + 0.05);
await screenshots('before');

// --- draw the box with the page's tool: the button, then two clicks on the canvas ---
t = Date.now();
const maxError = 0.5;
await page.fill('#max-error', String(maxError));
await page.click('#draw');
const refineResponse = page.waitForResponse((r) => r.url().endsWith('/refinements') && r.request().method() === 'POST', { timeout: 120000 * slow });
phase = 'after';
await page.mouse.click(screen.sw.x, screen.sw.y);
await sleep(300);
await page.mouse.click(screen.ne.x, screen.ne.y);
const posted = await refineResponse;
const answer = await posted.json();
check(posted.status() === 201, 'the box tool POSTed a refinement', `HTTP ${posted.status()} ${JSON.stringify(answer)}`);
const drawnBox = answer.bbox || [NaN, NaN, NaN, NaN];
const boxError = Math.max(...drawnBox.map((v, i) => Math.abs(v - box[i])));
check(boxError < 3 * grid.cellsize, 'the drawn box is the box clicked', `corners off by ${(boxError / grid.cellsize).toFixed(2)} posts`);
check(answer.version === record.version + 1, 'the refinement bumped the terrain version', `${record.version} -> ${answer.version}`);
await page.waitForFunction((v) => window.terrainViewer.state.current?.version === `1.0.${v}`, answer.version, { timeout: 60000 * slow });
const after = await waitDrawn('after');
lap('refine_to_drawn_s', t);
const newVersion = `1.0.${answer.version}`;
const refinedTiles = tiles.filter((x) => x.phase === 'after' && x.version === newVersion);
const deeper = refinedTiles.filter((x) => x.z > maxZoom);
check(refinedTiles.length > 0 && deeper.length > 0, 'after: tiles of the new version and of deeper levels were requested',
  `${refinedTiles.length} tiles of v${newVersion}, ${deeper.length} below level ${maxZoom}`);
check(after.maxLevel > maxZoom, `after: tiles deeper than level ${maxZoom} are drawn`,
  after.levels.map((l) => `z${l.z}:${l.tiles} tiles/${l.triangles} tri`).join(' ') + ` + ${after.upsampled} upsampled; ` +
  await page.evaluate(() => { const v = window.terrainViewer.viewer; const c = v.camera.positionCartographic;
    return `camera ${Cesium.Math.toDegrees(c.longitude).toFixed(5)},${Cesium.Math.toDegrees(c.latitude).toFixed(5)},${c.height.toFixed(0)} m; ` +
      v.scene.globe._surface._tilesToRender.map((t) => `${t.level}/${t.x}/${t.y}${t.data.terrainData?.wasCreatedByUpsampling() ? 'u' : ''}`).join(' '); }));
check(after.triangles > before.triangles, 'after: more triangles drawn', `${before.triangles} -> ${after.triangles}`);
const inside = samplePosts.filter((p) => p.lon > drawnBox[0] && p.lon < drawnBox[2] && p.lat > drawnBox[1] && p.lat < drawnBox[3]);
check(inside.length === samplePosts.length, 'every sample post lies in the drawn box', `${inside.length}/${samplePosts.length}`);
const h1 = await sampleHeights(inside);
checkHeights('after', inside, h1, maxError + 0.05);
const px1 = await pixels(screen.rect);
check(px1.fraction > 0.995, 'after: the canvas is all shaded terrain, no holes (refined tiles cover their whole rectangle)',
  `${(px1.fraction * 100).toFixed(2)} % terrain pixels`);
check(px1.boxPixels > 0 && px1.changed > 0.05 * px1.boxPixels, 'after: the pixels inside the box changed',
  `${px1.changed} of ${px1.boxPixels}`);
await screenshots('after');

// --- the before/after toggle shows the kept tiles again ---
t = Date.now();
phase = 'toggle';
await page.check('input[name=mode][value=before]');
const again = await waitDrawn('toggle-before');
check(again.maxLevel === maxZoom, 'toggle: "before" draws no refined level again', `max level ${again.maxLevel}`);
const h2 = await sampleHeights(samplePosts);
check(h2.every((h, i) => Math.abs(h - h0[i]) < 1e-6), 'toggle: "before" samples the same heights as before the refinement',
  h2.map((h, i) => (h - h0[i]).toFixed(6)).join(','));
check(again.answers.memory > 0 && again.answers.late === 0, 'toggle: "before" tiles came from the page\'s memory of the old version',
  JSON.stringify(again.answers));
await page.screenshot({ path: path.join(outDir, 'viewer-toggle-before.png') });
lap('toggle_s', t);

// --- what must not have happened at any point ---
const bad = tiles.filter((x) => x.status !== 200);
check(tiles.length > 0 && bad.length === 0, 'every tile response was 200', `${tiles.length} tiles, bad: ${bad.map((x) => `${x.status} ${x.url}`).slice(0, 5).join(' ')}`);
check(blocked.length === 0, 'no request left the server', blocked.slice(0, 5).join(' '));
const errors = await page.evaluate(() => window.terrainViewer.state.errors);
check(errors.length === 0, 'no terrainProvider.errorEvent', errors.join('; '));
check(consoleProblems.length === 0, 'no console error, tile error or page error', consoleProblems.slice(0, 5).join(' | '));

// The README's pictures: the wireframe shows where the refinement added triangles.
if (docsDir && failures === 0)
  for (const name of ['before', 'after'])
    fs.copyFileSync(path.join(outDir, `viewer-${name}-wireframe.png`), path.join(docsDir, `viewer-${name}.png`));
timings.total_s = +((Date.now() - t0) / 1000).toFixed(2);
console.log(`timings ${JSON.stringify(timings)}`);
// A graceful stop: a sanitizer report (leak, overflow) on the server's way out fails it.
const exit = await cleanup();
check(exit === 0, 'the server stopped cleanly on SIGTERM', `exit ${exit} (see ${outDir}/server.log)`);
console.log(failures ? `${failures} check(s) failed` : 'all checks passed');
process.exit(failures ? 1 : 0);
