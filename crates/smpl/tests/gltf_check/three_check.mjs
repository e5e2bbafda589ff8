// Loads a bodykit GLB with three.js's GLTFLoader in Node, plays its animation to each
// reference frame with an AnimationMixer, and measures the skinned + morphed vertices
// (SkinnedMesh.getVertexPosition, in world space) against bodykit's forward pass.
//
// usage: node three_check.mjs BODY.glb REFERENCE.json
// REFERENCE.json: {"frames":[...], "fps":F, "num_vertices":N, "vertices":"REF.bin"} where REF.bin
// holds float64 little-endian (frames, N, 3); optional "head"/"foot" vertex indices add the
// head's height above the foot along +Y. Prints {"max_deviation_m":...,"frames":[...]} (and
// "head_above_foot_m":[...]).
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

const [glbPath, refPath] = process.argv.slice(2);
if (!glbPath || !refPath) {
  console.error('usage: node three_check.mjs BODY.glb REFERENCE.json');
  process.exit(2);
}
const ref = JSON.parse(await readFile(refPath, 'utf8'));
const refBytes = await readFile(path.join(path.dirname(refPath), ref.vertices));
const expected = new Float64Array(refBytes.buffer, refBytes.byteOffset, refBytes.byteLength / 8);

const glb = await readFile(glbPath);
const gltf = await new Promise((resolve, reject) =>
  new GLTFLoader().parse(glb.buffer.slice(glb.byteOffset, glb.byteOffset + glb.byteLength), '', resolve, reject),
);
let mesh = null;
gltf.scene.traverse((o) => {
  if (o.isSkinnedMesh) mesh = o;
});
if (!mesh) throw new Error('no skinned mesh in the file');
const clip = gltf.animations[0];
const mixer = new THREE.AnimationMixer(gltf.scene);
// Play once and hold the last pose: a looping action wraps the final keyframe to time 0.
mixer.clipAction(clip).setLoop(THREE.LoopOnce, 1).play().clampWhenFinished = true;
const times = clip.tracks[0].times;

const n = ref.num_vertices;
if (mesh.geometry.attributes.position.count !== n) {
  throw new Error(`three.js mesh has ${mesh.geometry.attributes.position.count} vertices, reference ${n}`);
}
const v = new THREE.Vector3();
const perFrame = [];
const headAboveFoot = [];
const height = (i) => mesh.getVertexPosition(i, new THREE.Vector3()).applyMatrix4(mesh.matrixWorld).y;
ref.frames.forEach((frame, f) => {
  mixer.setTime(times[frame]);
  gltf.scene.updateMatrixWorld(true);
  let worst = 0;
  for (let i = 0; i < n; i++) {
    mesh.getVertexPosition(i, v).applyMatrix4(mesh.matrixWorld);
    const base = 3 * (f * n + i);
    worst = Math.max(worst, Math.abs(v.x - expected[base]), Math.abs(v.y - expected[base + 1]),
      Math.abs(v.z - expected[base + 2]));
  }
  perFrame.push(worst);
  if (ref.head !== undefined) headAboveFoot.push(height(ref.head) - height(ref.foot));
});
const result = { max_deviation_m: Math.max(...perFrame), frames: perFrame };
if (headAboveFoot.length) result.head_above_foot_m = headAboveFoot;
console.log(JSON.stringify(result));
