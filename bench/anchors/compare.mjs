// Delatin (greedy insertion) and meshoptimizer (meshopt_simplify) from npm on a grid TIN written by
// `terrain-lod triangulate` (its vertices are the grid posts, row-major from the north row), to the
// triangle counts given. Each result is written as a PLY in the TIN's own frame (so the project's
// `hausdorff` command measures it beside our meshes) and measured here by its vertical error at
// every post, the figure anchors.md reports.
//   node compare.mjs TIN.ply WIDTH HEIGHT OUTDIR T1,T2,...   -> JSON lines on stdout
import fs from 'node:fs';
import Delatin from 'delatin';
import { MeshoptSimplifier } from 'meshoptimizer';

const [tinPath, W, H, outDir, counts] = process.argv.slice(2);
const w = Number(W), h = Number(H);

function readPly(path) {
  const buf = fs.readFileSync(path);
  const end = buf.indexOf('end_header\n') + 'end_header\n'.length;
  const header = buf.subarray(0, end).toString();
  const nv = Number(/element vertex (\d+)/.exec(header)[1]);
  const nf = Number(/element face (\d+)/.exec(header)[1]);
  const comments = header.split('\n').filter((l) => l.startsWith('comment '));
  const pos = new Float64Array(3 * nv);
  let o = end;
  for (let i = 0; i < 3 * nv; ++i, o += 8) pos[i] = buf.readDoubleLE(o);
  const tri = new Uint32Array(3 * nf);
  for (let f = 0; f < nf; ++f) {
    if (buf[o] !== 3) throw new Error('faces must be triangles');
    o += 1;
    for (let k = 0; k < 3; ++k, o += 4) tri[3 * f + k] = buf.readUInt32LE(o);
  }
  return { pos, tri, comments };
}

function area2(pos, a, b, c) {
  return (pos[3 * b] - pos[3 * a]) * (pos[3 * c + 1] - pos[3 * a + 1]) - (pos[3 * b + 1] - pos[3 * a + 1]) * (pos[3 * c] - pos[3 * a]);
}

// Triangles over TIN vertex ids: orient them counter-clockwise in xy (Delatin's grid y runs south),
// counting those that had to be turned (meshoptimizer's folds), then measure every post.
function measure(pos, tris) {
  let flipped = 0;
  const out = [];
  for (let t = 0; t < tris.length; t += 3) {
    let [a, b, c] = [tris[t], tris[t + 1], tris[t + 2]];
    const s = area2(pos, a, b, c);
    if (s < 0) [b, c] = [c, b];
    if (s <= 0) ++flipped;
    out.push(a, b, c);
  }
  return { out, flipped };
}

function verticalAtPosts(pos, tris) {
  const n = w * h;
  const err = new Float64Array(n).fill(-1);
  for (let t = 0; t < tris.length; t += 3) {
    const a = tris[t], b = tris[t + 1], c = tris[t + 2];
    const d = area2(pos, a, b, c);
    if (!(d > 0)) continue;
    const cols = [a % w, b % w, c % w], rows = [Math.floor(a / w), Math.floor(b / w), Math.floor(c / w)];
    const c0 = Math.min(...cols), c1 = Math.max(...cols), r0 = Math.min(...rows), r1 = Math.max(...rows);
    for (let r = r0; r <= r1; ++r)
      for (let q = c0; q <= c1; ++q) {
        const p = r * w + q;
        if (err[p] >= 0) continue;
        const la = area2(pos, p, b, c) / d, lb = area2(pos, a, p, c) / d, lc = 1 - la - lb;
        if (la < -1e-9 || lb < -1e-9 || lc < -1e-9) continue;
        const z = la * pos[3 * a + 2] + lb * pos[3 * b + 2] + lc * pos[3 * c + 2];
        err[p] = Math.abs(z - pos[3 * p + 2]);
      }
  }
  let max = 0, sum2 = 0, outside = 0;
  for (let p = 0; p < n; ++p) {
    if (err[p] < 0) { ++outside; continue; }
    max = Math.max(max, err[p]);
    sum2 += err[p] * err[p];
  }
  return { max, rms: Math.sqrt(sum2 / Math.max(1, n - outside)), outside };
}

function writePly(path, pos, tris, comments) {
  const used = new Map();
  const verts = [];
  const faces = new Uint32Array(tris.length);
  for (let i = 0; i < tris.length; ++i) {
    let k = used.get(tris[i]);
    if (k === undefined) { k = verts.length; used.set(tris[i], k); verts.push(tris[i]); }
    faces[i] = k;
  }
  const header = ['ply', 'format binary_little_endian 1.0', ...comments, `element vertex ${verts.length}`,
    'property double x', 'property double y', 'property double z', `element face ${tris.length / 3}`,
    'property list uchar uint vertex_indices', 'end_header', ''].join('\n');
  const body = Buffer.alloc(verts.length * 24 + (tris.length / 3) * 13);
  let o = 0;
  for (const v of verts) for (let k = 0; k < 3; ++k, o += 8) body.writeDoubleLE(pos[3 * v + k], o);
  for (let f = 0; f < tris.length; f += 3) {
    body[o++] = 3;
    for (let k = 0; k < 3; ++k, o += 4) body.writeUInt32LE(faces[f + k], o);
  }
  fs.writeFileSync(path, Buffer.concat([Buffer.from(header), body]));
}

const { pos, tri, comments } = readPly(tinPath);
if (pos.length / 3 !== w * h) throw new Error(`the TIN has ${pos.length / 3} vertices, not ${w} x ${h} posts`);
const heights = new Float64Array(w * h);
for (let i = 0; i < w * h; ++i) heights[i] = pos[3 * i + 2];
// Measured in a frame linear in the grid (x = column x post spacing east, y = -row x spacing
// north, z the TIN's): there the border posts lie exactly on the border edges, as in anchors.md's
// frame; in the TIN's ENU frame the grid lines bow by centimetres and border posts fall outside.
const sx = Math.abs(pos[3] - pos[0]), sy = Math.abs(pos[3 * w + 1] - pos[1]);
const grid = new Float64Array(3 * w * h);
for (let i = 0; i < w * h; ++i) {
  grid[3 * i] = (i % w) * sx;
  grid[3 * i + 1] = -Math.floor(i / w) * sy;
  grid[3 * i + 2] = pos[3 * i + 2];
}
await MeshoptSimplifier.ready;
const pos32 = new Float32Array(pos);

for (const target of counts.split(',').map(Number)) {
  // Delatin: insert the worst post until the count is reached (it adds two triangles a step inside,
  // one on the border, so it may end one above).
  let t0 = performance.now();
  const d = new Delatin(heights, w, h);
  while (d.triangles.length / 3 < target) d.refine();
  const dms = performance.now() - t0;
  const ids = new Uint32Array(d.triangles.length);
  for (let i = 0; i < ids.length; ++i) ids[i] = d.coords[2 * d.triangles[i] + 1] * w + d.coords[2 * d.triangles[i]];
  const dm = measure(grid, ids);
  writePly(`${outDir}/delatin-${target}.ply`, pos, dm.out, comments);
  console.log(JSON.stringify({ method: 'delatin', target, triangles: dm.out.length / 3, ms: dms, flipped: dm.flipped,
    vertical: verticalAtPosts(grid, dm.out) }));

  // meshoptimizer: the default simplifier (no flags), error bound relaxed so the count decides.
  t0 = performance.now();
  const [idx] = MeshoptSimplifier.simplify(tri, pos32, 3, 3 * target, 1.0, []);
  const mms = performance.now() - t0;
  const mm = measure(grid, idx);
  writePly(`${outDir}/meshopt-${target}.ply`, pos, mm.out, comments);
  console.log(JSON.stringify({ method: 'meshoptimizer', target, triangles: mm.out.length / 3, ms: mms, flipped: mm.flipped,
    vertical: verticalAtPosts(grid, mm.out) }));
}
