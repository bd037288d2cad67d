// terrain-lod viewer: CesiumJS on the quantized-mesh tiles of the server that serves this page.
// No Cesium ion, no base imagery, nothing fetched from anywhere else. A terrain picker, a
// wireframe toggle, a per-level table of what is drawn (tiles, triangles, the server's error and
// CesiumJS's geometric error), a box tool that POSTs a refinement and reloads the tiles, and a
// before/after toggle.
//
// "Before" is honest about its source: the service serves only the current version of each tile,
// so this page keeps the tile data it received before the last refinement and shows those again.
// A tile it never received is fetched now (the panel counts them): outside the refined box it is
// byte-identical, inside it is the refined tile.
'use strict';

const params = new URLSearchParams(location.search);
const state = {
  terrain: null,        // GET /v1/terrains/{id} record of the shown terrain
  current: null,        // provider of the newest version
  before: null,         // provider of the version before the last refinement, kept tiles frozen
  mode: 'after',
  refinements: [],      // the terrain's refinements (GET .../refinements, then POST answers)
  errors: [],           // terrainProvider.errorEvent messages
  tileLoads: 0,         // tiles received from the server by any provider of this page
  stats: null,          // last per-frame summary (see updateStats)
};
const KEEP_TILES = 5000;  // tile data kept per provider for the "before" view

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

// A CesiumTerrainProvider on the terrain's layer.json whose tile requests are counted, and whose
// tile data is kept (up to KEEP_TILES) so it can be shown again as "before" once frozen.
async function makeProvider(id) {
  const provider = await Cesium.CesiumTerrainProvider.fromUrl(`/v1/terrains/${id}/`, { requestVertexNormals: true });
  const kept = new Map();
  const request = provider.requestTileGeometry.bind(provider);
  provider.kept = kept;
  provider.frozen = false;
  provider.fetchedWhileFrozen = 0;
  provider.requestTileGeometry = (x, y, level, req) => {
    const key = `${level}/${x}/${y}`;
    if (provider.frozen && kept.has(key)) return Promise.resolve(kept.get(key));
    const promise = request(x, y, level, req);
    if (!promise) return promise;  // throttled: Cesium asks again later
    return promise.then((data) => {
      state.tileLoads++;
      if (provider.frozen) provider.fetchedWhileFrozen++;
      else if (kept.size < KEEP_TILES) kept.set(key, data);
      return data;
    });
  };
  provider.errorEvent.addEventListener((e) => {
    state.errors.push(e.message || String(e));
    status(`tile error: ${e.message}`, true);
  });
  return provider;
}

function boundsRectangle(b) { return Cesium.Rectangle.fromDegrees(b[0], b[1], b[2], b[3]); }

// Looks at the middle of a [w,s,e,n] box from the south, tilted, from far enough to see it all.
function flyToBox(box, pitchDegrees = -50) {
  const rect = boundsRectangle(box);
  const center = Cesium.Rectangle.center(rect);
  center.height = globe.getHeight(center) ?? 0;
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
  state.refinements = (await getJson(`/v1/terrains/${id}/refinements`)).refinements;
  setModeButtons();
  viewer.terrainProvider = state.current;
  $('terrain').value = id;
  $('max-error').max = record.target_error;
  $('max-error').value = Math.min(Number($('max-error').value), record.target_error / 2);
  lightFrom(record.bounds);
  flyToBox(record.bounds);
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

// "after" shows the newest tiles, "before" the tiles kept from before the last refinement.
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
  state.refinements.push(answer);
  state.terrain = await getJson(`/v1/terrains/${id}`);
  // Freeze the provider that was current (its layer.json is the old version's) and reload.
  const old = state.mode === 'before' ? state.before : state.current;
  old.frozen = true;
  state.before = old;
  state.current = await makeProvider(id);
  state.mode = 'after';
  viewer.terrainProvider = state.current;
  setModeButtons();
  outlineBox(answer.bbox, Cesium.Color.YELLOW);
  status(`refined in ${answer.seconds.toFixed(2)} s: version ${answer.version}, new tiles loading`);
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
  let fill = 0;
  for (const tile of tiles) {
    const s = tile.data;
    // A fill tile is a placeholder CesiumJS makes up while data loads: not from the server.
    if (!s || !s.mesh || s.renderedMesh !== s.mesh) { fill++; continue; }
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
    tilesLoaded: globe.tilesLoaded, rendered: tiles.length, fill, levels: rows,
    triangles: rows.reduce((n, r) => n + r.triangles, 0), maxLevel: rows.length ? rows[rows.length - 1].z : -1,
    mode: state.mode,
    keptShown: state.mode === 'before' ? state.before.kept.size : 0,
    fetchedWhileFrozen: state.before ? state.before.fetchedWhileFrozen : 0,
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
  const note = st.mode === 'before' ? ` · before: ${st.fetchedWhileFrozen} tiles fetched after the refinement` : '';
  $('stats').tFoot.innerHTML = `<tr><td>all</td><td>${st.rendered - st.fill}</td><td>${st.triangles}</td>` +
    `<td colspan="2">${st.tilesLoaded ? 'loaded' : 'loading'}${st.fill ? `, ${st.fill} placeholders` : ''}${note}</td></tr>`;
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
