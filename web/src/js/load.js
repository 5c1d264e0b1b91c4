// Loading a .glb into a scene, and the part-label colour mode (the `_PART` vertex attribute
// spa writes; three.js's GLTFLoader names it `_part`).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

// One colour per SMPL-X part id (spa/body/parts.h); ids past the list wrap around.
const PALETTE = [0xe6194b, 0x3cb44b, 0x4363d8, 0xf58231, 0x911eb4, 0x46f0f0, 0xf032e6, 0xbcf60c, 0xfabebe, 0x008080];

// The file is read with fetch + arrayBuffer(), not GLTFLoader.load: three's FileLoader reads the
// body chunk by chunk through a stream reader (for progress events), and chromium then reports a
// no-store response that arrived whole as aborted (net::ERR_ABORTED; playwright issue #42742;
// web/tests/no_store_abort_repro.mjs), which other servers than spa view may send.
export async function loadGlb(url) {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`${url}: HTTP ${res.status} ${res.statusText}`);
  const data = await res.arrayBuffer();
  const gltf = await new GLTFLoader().parseAsync(data, new URL('.', new URL(url, document.baseURI)).href);
  const meshes = [];
  gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
  if (!meshes.length) throw new Error(`${url}: no mesh in the file`);
  for (const m of meshes) {
    m.frustumCulled = false;  // skinned / morphed bounds are the rest pose's
    // Morph targets without normal targets (spa's baked files) would be lit with the rest pose's
    // normals: limbs that moved turn black. Normals from the shown surface instead.
    const morphs = m.geometry.morphAttributes;
    if (morphs.position?.length && !morphs.normal?.length) {
      m.material.flatShading = true;
      m.material.needsUpdate = true;
    }
    m.userData.colours = m.geometry.getAttribute('color') ?? null;
  }
  return { scene: gltf.scene, clip: gltf.animations[0] ?? null, meshes, hasParts: meshes.some((m) => m.geometry.getAttribute('_part')) };
}

// Shows part colours (on) or the file's own vertex colours (off).
export function setPartMode(model, on) {
  for (const m of model.meshes) {
    const part = m.geometry.getAttribute('_part');
    if (!part) continue;
    if (!m.userData.partColours) {
      const c = new Float32Array(part.count * 3);
      const col = new THREE.Color();
      for (let i = 0; i < part.count; i++) {
        col.setHex(PALETTE[Math.abs(Math.round(part.getX(i))) % PALETTE.length]).convertSRGBToLinear();
        c.set([col.r, col.g, col.b], 3 * i);
      }
      m.userData.partColours = new THREE.BufferAttribute(c, 3);
    }
    const colours = on ? m.userData.partColours : m.userData.colours;
    if (colours) m.geometry.setAttribute('color', colours);
    else m.geometry.deleteAttribute('color');
    m.material.vertexColors = Boolean(colours);
    m.material.needsUpdate = true;
  }
}
