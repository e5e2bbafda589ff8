// Writes the references blender_check.py and three_check.mjs compare a Z-up capture's GLB
// with, from bodykit's OBJs of the checked frames (`bodykit export --frame T -o fT.obj`, the
// capture's own world): capture.json/.bin (the OBJs as they are, in Blender's Z-up axes) and
// reference.json/.bin (turned to glTF's +Y up: (x, y, z) -> (x, z, -y)). The head and foot
// are the highest and lowest vertex of the first frame.
//
// usage: node obj_reference.mjs DIR FPS T1 T2 ...   (reads DIR/fT.obj, writes into DIR)
import { readFile, writeFile } from 'node:fs/promises';
import path from 'node:path';

const [dir, fps, ...frames] = process.argv.slice(2);
if (!dir || !fps || frames.length === 0) {
  console.error('usage: node obj_reference.mjs DIR FPS T1 T2 ...');
  process.exit(2);
}
const meshes = [];
for (const t of frames) {
  const text = await readFile(path.join(dir, `f${t}.obj`), 'utf8');
  meshes.push(text.split('\n').filter((l) => l.startsWith('v ')).map((l) => l.split(/\s+/).slice(1, 4).map(Number)));
}
const n = meshes[0].length;
const capture = new Float64Array(frames.length * n * 3);
const gltf = new Float64Array(frames.length * n * 3);
meshes.forEach((vertices, f) => {
  vertices.forEach(([x, y, z], i) => {
    capture.set([x, y, z], 3 * (f * n + i));
    gltf.set([x, z, -y], 3 * (f * n + i));
  });
});
const heights = meshes[0].map((v) => v[2]);
const head = heights.indexOf(Math.max(...heights));
const foot = heights.indexOf(Math.min(...heights));
const base = { frames: frames.map(Number), fps: Number(fps), num_vertices: n, head, foot };
await writeFile(path.join(dir, 'capture.bin'), Buffer.from(capture.buffer));
await writeFile(path.join(dir, 'reference.bin'), Buffer.from(gltf.buffer));
await writeFile(path.join(dir, 'capture.json'), JSON.stringify({ ...base, vertices: 'capture.bin', axes: 'blender' }));
await writeFile(path.join(dir, 'reference.json'), JSON.stringify({ ...base, vertices: 'reference.bin' }));
