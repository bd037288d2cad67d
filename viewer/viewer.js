// terrain-lod viewer: CesiumJS on the quantized-mesh tiles of the server that serves this page.
// No Cesium ion, no base imagery, nothing fetched from anywhere else. A terrain picker, a
// wireframe toggle, a per-level table of what is drawn (tiles, triangles, the server's error and
// CesiumJS's geometric error), a box tool that POSTs a refinement and reloads the tiles, and a
// before/after toggle.
//
// "Before" is the provider of the previous layer.json. Its tile URLs carry the old version
// (?v=1.0.N) and the service serves only the current tiles, so this page keeps the tile bytes it
// received, by URL, and answers old URLs from them. An old URL it never fetched comes back from
// the server with the current (refined) tile: the panel counts those.
'use strict';

const params = new URLSearchParams(location.search);
const state = {
  terrain: null,        // GET /v1/terrains/{id} record of the shown terrain
  current: null,        // provider of the newest version
  latestVersion: null,  // layer.json version the server serves now
  before: null,         // provider of the version before the last refinement
  mode: 'after',
  refinements: [],      // the terrain's refinements (GET .../refinements, then POST answers)
  errors: [],           // terrainProvider.errorEvent messages
  stats: null,          // last per-frame summary (see updateStats)
};

// Lite settings: software WebGL (SwiftShader) draws about 10 frames/s with these instead of 1-2.
const viewer = new Cesium.Viewer('globe', {
  baseLayer: false,
  baseLayerPicker: false,
  geocoder: false,
  homeButton: false,
  sceneModePicker: false,
  navigationHelpButton: false,
  animation: false,
  timeline: false,
  fullscreenButton: false,
  infoBox: false,
  selectionIndicator: false,
  skyBox: false,
  skyAtmosphere: false,
  msaaSamples: 1,
  // Lets tests and users read the canvas pixels (toDataURL, getImageData) after a frame.
  contextOptions: { webgl: { preserveDrawingBuffer: true } },
});
const scene = viewer.scene;
const globe = scene.globe;
globe.showGroundAtmosphere = false;
scene.fog.enabled = false;
scene.postProcessStages.fxaa.enabled = false;
globe.baseColor = Cesium.Color.fromCssColorString('#cfc6ae');
globe.enableLighting = true;  // shaded relief from the tiles' octvertexnormals, no imagery needed

const $ = (id) => document.getElementById(id);
function status(text, isError = false) {
  $('status').textContent = text;
  $('status').className = isError ? 'error' : '';
}

async function getJson(url, init) {
  const r = await fetch(url, init);
  const body = await r.json().catch(() => ({}));
  if (!r.ok) throw new Error(`${r.status} ${body.title || r.statusText}: ${body.detail || url}`);
  return body;
}

// A CesiumTerrainProvider on the terrain's layer.json whose tile errors are collected.
async function makeProvider(id) {
  const url = `/v1/terrains/${id}/`;
  const layer = await getJson(`${url}layer.json`);
  const provider = await Cesium.CesiumTerrainProvider.fromUrl(url, { requestVertexNormals: true });
  // CesiumJS asks for every level-0 tile (with metadataAvailability it assumes they all exist),
  // also one that layer.json does not list, like the other hemisphere of a small terrain: the bare
  // ellipsoid stands in for it instead of a 404.
  const roots = (layer.available && layer.available[0]) || [];
  const request = provider.requestTileGeometry.bind(provider);
  provider.requestTileGeometry = (x, y, level, req) => {
    if (level === 0 && !roots.some((r) => x >= r.startX && x <= r.endX && y >= r.startY && y <= r.endY)) {
      const ellipsoid = new Cesium.HeightmapTerrainData({ buffer: new Uint16Array(4), width: 2, height: 2, childTileMask: 0 });
      ellipsoid.standIn = true;
      return Promise.resolve(ellipsoid);
    }
    return request(x, y, level, req);
  };
  provider.version = layer.version;
  state.latestVersion = layer.version;
  provider.errorEvent.addEventListener((e) => {
    state.errors.push(e.message || String(e));
    status(`tile error: ${e.message}`, true);
  });
  return provider;
}

// Tile bytes by URL (the URL names the version: the bytes never change under it), oldest out
// first past the limit, and per version how each tile request was answered.
const tileStore = { bytes: new Map(), size: 0, limit: 256 << 20 };
const tileAnswers = new Map();  // version -> { server, memory, late, lateOutside }
function countAnswer(version, kind) {
  const a = tileAnswers.get(version) || { server: 0, memory: 0, late: 0, lateOutside: 0 };
  a[kind]++;
  tileAnswers.set(version, a);
}
const fetchArrayBuffer = Cesium.Resource.prototype.fetchArrayBuffer;
Cesium.Resource.prototype.fetchArrayBuffer = function () {
  const url = this.url;
  const version = (url.match(/\.terrain\?v=([\d.]+)/) || [])[1];
  if (!version) return fetchArrayBuffer.call(this);
  const kept = tileStore.bytes.get(url);
  if (kept) {
    countAnswer(version, 'memory');
    return Promise.resolve(kept.slice(0));
  }
  const promise = fetchArrayBuffer.call(this);
  if (!promise) return promise;  // throttled: CesiumJS asks again later
  return promise.then((buffer) => {
    if (version !== state.latestVersion) {
      // The server answered with a newer tile: do not keep it as this version's. Outside every
      // refinement box a tile is the same in both versions, so only one under a box is wrong.
      countAnswer(version, underRefinement(url) ? 'late' : 'lateOutside');
    } else if (buffer) {
      countAnswer(version, 'server');
      tileStore.bytes.set(url, buffer.slice(0));
      tileStore.size += buffer.byteLength;
      for (const [u, b] of tileStore.bytes) {
        if (tileStore.size <= tileStore.limit) break;
        tileStore.bytes.delete(u);
        tileStore.size -= b.byteLength;
      }
    }
    return buffer;
  });
};

// True when the tile of a .../{z}/{x}/{y}.terrain URL (TMS, geographic) overlaps a refinement box.
function underRefinement(url) {
  const m = url.match(/\/(\d+)\/(\d+)\/(\d+)\.terrain/);
  if (!m) return true;
  const size = 180 / 2 ** Number(m[1]);
  const w = -180 + Number(m[2]) * size, s = -90 + Number(m[3]) * size;
  return state.refinements.some(({ bbox: [bw, bs, be, bn] }) => w < be && w + size > bw && s < bn && s + size > bs);
}

function boundsRectangle(b) { return Cesium.Rectangle.fromDegrees(b[0], b[1], b[2], b[3]); }

// Looks at the middle of a [w,s,e,n] box from the south, tilted, from far enough to see it all.
async function flyToBox(box, pitchDegrees = -50) {
  const rect = boundsRectangle(box);
  let center = Cesium.Rectangle.center(rect);
  // The terrain's height there (the camera would start inside a mountain otherwise).
  try {
    [center] = await Cesium.sampleTerrainMostDetailed(viewer.terrainProvider, [center], true);
  } catch (e) {
    state.errors.push(`no terrain height at the view centre: ${e.message || e}`);
    status(state.errors[state.errors.length - 1], true);
    center.height = 0;
  }
  const diag = Cesium.Cartesian3.distance(
    Cesium.Cartesian3.fromRadians(rect.west, rect.south), Cesium.Cartesian3.fromRadians(rect.east, rect.north));
  viewer.camera.lookAt(Cesium.Cartographic.toCartesian(center),
    new Cesium.HeadingPitchRange(0, Cesium.Math.toRadians(pitchDegrees), diag * 1.1));
  viewer.camera.lookAtTransform(Cesium.Matrix4.IDENTITY);  // free the camera again for the mouse
  scene.requestRender();
}

// A fixed light from the north-west, 45 degrees up, over the terrain: the relief looks the same
// whatever the clock says.
function lightFrom(box) {
  const center = Cesium.Cartesian3.fromDegrees((box[0] + box[2]) / 2, (box[1] + box[3]) / 2);
  const enu = Cesium.Transforms.eastNorthUpToFixedFrame(center);
  const local = new Cesium.Cartesian3(1, -1, -1.4);  // travelling towards the south-east and down
  const dir = Cesium.Matrix4.multiplyByPointAsVector(enu, local, new Cesium.Cartesian3());
  scene.light = new Cesium.DirectionalLight({ direction: Cesium.Cartesian3.normalize(dir, dir), intensity: 2.2 });
}

async function loadTerrainList() {
  const list = (await getJson('/v1/terrains')).terrains;
  const select = $('terrain');
  select.innerHTML = '';
  for (const t of list) {
    const o = document.createElement('option');
    o.value = t.id;
    o.textContent = `${t.name || t.id.slice(0, 8)} (${t.state})`;
    o.disabled = t.state !== 'ready';
    select.appendChild(o);
  }
  return list;
}

async function selectTerrain(id) {
  status('loading terrain');
  const record = await getJson(`/v1/terrains/${id}`);
  if (record.state !== 'ready') throw new Error(`terrain ${id} is ${record.state}, not ready`);
  state.terrain = record;
  state.current = await makeProvider(id);
  state.before = null;
  state.mode = 'after';
  state.refinements = (await getJson(`/v1/terrains/${id}/refinements`)).refinements;
  setModeButtons();
  viewer.terrainProvider = state.current;
  $('terrain').value = id;
  $('max-error').max = record.target_error;
  $('max-error').value = Math.min(Number($('max-error').value), record.target_error / 2);
  lightFrom(record.bounds);
  await flyToBox(record.bounds);
  viewer.entities.removeAll();
  history.replaceState(null, '', `?terrain=${id}`);
  status(`${record.name}: ${record.counts.triangles} TIN triangles, levels ${record.levels.min_zoom}-${record.levels.max_zoom}, version ${record.version}`);
}

function setModeButtons() {
  for (const r of document.querySelectorAll('input[name=mode]')) {
    r.disabled = !state.before;
    r.checked = r.value === state.mode;
  }
}

// "after" shows the newest tiles, "before" the previous version's (see the top of this file).
function setMode(mode) {
  if (mode === 'before' && !state.before) throw new Error('no refinement yet: nothing to compare with');
  state.mode = mode;
  viewer.terrainProvider = mode === 'before' ? state.before : state.current;
  setModeButtons();
  scene.requestRender();
}

function outlineBox(box, color) {
  const [w, s, e, n] = box;
  viewer.entities.add({
    polyline: {
      positions: Cesium.Cartesian3.fromDegreesArray([w, s, e, s, e, n, w, n, w, s]),
      clampToGround: true,
      width: 3,
      material: color,
    },
  });
}

// POST a refinement of `box` ([w,s,e,n] degrees) to `maxError` metres, then load the new version.
// The drawing tool ends here; so can a script (window.terrainViewer.refine).
async function refine(box, maxError) {
  const id = state.terrain.id;
  status(`refining [${box.map((v) => v.toFixed(4)).join(', ')}] to ${maxError} m`);
  const headers = { 'Content-Type': 'application/json' };
  const token = $('token').value.trim();
  if (token) headers.Authorization = `Bearer ${token}`;
  const answer = await getJson(`/v1/terrains/${id}/refinements`, {
    method: 'POST', headers, body: JSON.stringify({ bbox: box, max_error: maxError }),
  });
  state.latestVersion = `1.0.${answer.version}`;  // layer.json's version from now on (api/openapi.yaml)
  state.refinements.push(answer);
  state.terrain = await getJson(`/v1/terrains/${id}`);
  // Keep the provider that was current (the old version's layer.json) for "before", and reload.
  state.before = state.current;
  state.current = await makeProvider(id);
  state.mode = 'after';
  viewer.terrainProvider = state.current;
  setModeButtons();
  outlineBox(answer.bbox, Cesium.Color.YELLOW);
  status(`refined in ${answer.seconds.toFixed(2)} s: version ${answer.version}, tiles reloaded`);
  return answer;
}

// Box tool: the first click sets a corner, the second the opposite one, then refine().
const drawing = { active: false, first: null, preview: null };
function startDrawing() {
  drawing.active = true;
  drawing.first = null;
  $('draw').classList.add('active');
  status('click the first corner of the box on the terrain');
}
function pickTerrain(windowPosition) {
  const ray = viewer.camera.getPickRay(windowPosition);
  const p = ray && globe.pick(ray, scene);
  return p ? Cesium.Cartographic.fromCartesian(p) : undefined;
}
const handler = new Cesium.ScreenSpaceEventHandler(viewer.canvas);
handler.setInputAction((click) => {
  if (!drawing.active) return;
  const c = pickTerrain(click.position);
  if (!c) return status('that click missed the terrain', true);
  if (!drawing.first) {
    drawing.first = c;
    drawing.preview = viewer.entities.add({
      rectangle: {
        coordinates: new Cesium.CallbackProperty(() => drawing.rect, false),
        material: Cesium.Color.YELLOW.withAlpha(0.25),
      },
    });
    drawing.rect = Cesium.Rectangle.fromCartographicArray([c, c]);
    return status('click the opposite corner');
  }
  const a = drawing.first;
  drawing.active = false;
  $('draw').classList.remove('active');
  viewer.entities.remove(drawing.preview);
  const deg = Cesium.Math.toDegrees;
  const box = [deg(Math.min(a.longitude, c.longitude)), deg(Math.min(a.latitude, c.latitude)),
    deg(Math.max(a.longitude, c.longitude)), deg(Math.max(a.latitude, c.latitude))];
  refine(box, Number($('max-error').value)).catch((e) => status(e.message, true));
}, Cesium.ScreenSpaceEventType.LEFT_CLICK);
handler.setInputAction((move) => {
  if (!drawing.active || !drawing.first) return;
  const c = pickTerrain(move.endPosition);
  if (c) drawing.rect = Cesium.Rectangle.fromCartographicArray([drawing.first, c]);
}, Cesium.ScreenSpaceEventType.MOUSE_MOVE);

// What is drawn, per level. QuadtreePrimitive._tilesToRender and GlobeSurfaceTileProvider._debug
// are not public API; CesiumJS's own inspector reads them the same way.
function updateStats() {
  const tiles = globe._surface._tilesToRender;
  const levels = new Map();
  let fill = 0, upsampled = 0, standIns = 0;
  for (const tile of tiles) {
    const s = tile.data;
    // Not from the server: a fill tile is a placeholder CesiumJS makes up while data loads; an
    // upsampled one is a parent's triangles cut smaller where the server has no deeper tile.
    if (!s || !s.mesh || s.renderedMesh !== s.mesh) { fill++; continue; }
    if (s.terrainData && s.terrainData.standIn) { standIns++; continue; }
    if (s.terrainData && s.terrainData.wasCreatedByUpsampling()) { upsampled++; continue; }
    const l = levels.get(tile.level) || { tiles: 0, triangles: 0 };
    l.tiles++;
    l.triangles += s.mesh.indexCountWithoutSkirts / 3;
    levels.set(tile.level, l);
  }
  const maxZoom = state.terrain ? state.terrain.levels.max_zoom : -1;
  const built = state.terrain?.details?.levels || [];
  const rows = [...levels.entries()].sort((a, b) => a[0] - b[0]).map(([z, l]) => {
    const b = built.find((e) => e.z === z);
    let err = b ? `≤ ${b.measured_error_m.toFixed(1)} m` : '';
    if (z > maxZoom) err = `≤ ${Math.max(...state.refinements.map((r) => r.max_error))} m (refined)`;
    return { z, tiles: l.tiles, triangles: l.triangles, server: err,
      cesium: viewer.terrainProvider.getLevelMaximumGeometricError(z) };
  });
  state.stats = {
    tilesLoaded: globe.tilesLoaded, rendered: tiles.length, fill, upsampled, standIns, levels: rows,
    triangles: rows.reduce((n, r) => n + r.triangles, 0), maxLevel: rows.length ? rows[rows.length - 1].z : -1,
    mode: state.mode, version: viewer.terrainProvider.version,
    answers: { ...(tileAnswers.get(viewer.terrainProvider.version) || { server: 0, memory: 0, late: 0, lateOutside: 0 }) },
  };
  return state.stats;
}
let lastTable = 0;
scene.postRender.addEventListener(() => {
  const now = performance.now();
  if (now - lastTable < 300) return;
  lastTable = now;
  const st = updateStats();
  $('stats').tBodies[0].innerHTML = st.levels.map((r) =>
    `<tr><td>${r.z}</td><td>${r.tiles}</td><td>${r.triangles}</td><td>${r.server}</td><td>${r.cesium.toFixed(1)} m</td></tr>`).join('');
  const a = st.answers;
  const note = ` · v${st.version} tiles: ${a.server} fetched, ${a.memory} from memory` +
    (a.late ? `, ${a.late} fetched after the refinement under its box (refined)` : '') +
    (a.lateOutside ? `, ${a.lateOutside} fetched after it outside the box (unchanged)` : '');
  const server = st.levels.reduce((n, r) => n + r.tiles, 0);
  $('stats').tFoot.innerHTML = `<tr><td>all</td><td>${server}</td><td>${st.triangles}</td>` +
    `<td colspan="2">${st.tilesLoaded ? 'loaded' : 'loading'}${st.upsampled ? `, ${st.upsampled} upsampled by CesiumJS` : ''}` +
    `${st.fill ? `, ${st.fill} placeholders` : ''}${note}</td></tr>`;
});

$('wireframe').addEventListener('change', (e) => {
  globe._surface.tileProvider._debug.wireframe = e.target.checked;
  scene.requestRender();
});
$('draw').addEventListener('click', startDrawing);
$('terrain').addEventListener('change', (e) => selectTerrain(e.target.value).catch((err) => status(err.message, true)));
for (const r of document.querySelectorAll('input[name=mode]'))
  r.addEventListener('change', (e) => setMode(e.target.value));

// Start: the terrain named in ?terrain=, else the first ready one.
const ready = (async () => {
  const list = await loadTerrainList();
  const wanted = params.get('terrain') || (list.find((t) => t.state === 'ready') || {}).id;
  if (!wanted) return status('no ready terrain on this server yet: upload one (see samples/walkthrough.sh)');
  await selectTerrain(wanted);
})().catch((e) => { status(e.message, true); throw e; });

window.terrainViewer = { viewer, state, ready, selectTerrain, refine, setMode, flyToBox, startDrawing, updateStats };
