// The viewer page: ?a=URL[&b=URL] loads one .glb, or two side by side on one clock; optional
// &cam=ex,ey,ez,fx,fy,fz,ux,uy,uz,fov&size=WxH fixes the camera (spa's render camera) and canvas.
// window.spaViewer exposes the state for scripts and the browser test.
import { loadGlb, setPartMode } from './load.js';
import { Playback } from './playback.js';
import { bindControls } from './ui.js';
import { View } from './view.js';

const status = document.getElementById('status');
const api = (window.spaViewer = { ready: false, error: null });

async function main() {
  const params = new URLSearchParams(location.search);
  const urls = ['a', 'b'].map((k) => params.get(k)).filter(Boolean);
  if (!urls.length) throw new Error('no file: open this page with ?a=FILE.glb[&b=OTHER.glb]');
  const models = await Promise.all(urls.map(loadGlb));
  const views = models.map((m, i) => new View(document.getElementById('views'), m, decodeURIComponent(urls[i].split('/').pop())));
  if (params.get('cam')) {
    const c = params.get('cam').split(',').map(Number), [w, h] = (params.get('size') ?? '512x512').split('x').map(Number);
    if (c.length !== 10 || c.some(Number.isNaN) || !(w > 0 && h > 0)) throw new Error(`bad cam=${params.get('cam')} / size`);
    for (const v of views) v.setCamera({ eye: c.slice(0, 3), forward: c.slice(3, 6), up: c.slice(6, 9), fov: c[9] }, w, h);
  }
  const playback = new Playback(models);
  const hasParts = models.some((m) => m.hasParts);
  const onParts = (on) => { for (const m of models) setPartMode(m, on); api.parts = on; };
  const refresh = bindControls(playback, { hasParts, onParts });
  let last = performance.now();
  const tick = (now) => {
    playback.advance((now - last) / 1000);
    last = now;
    refresh();
    for (const v of views) v.render();
    api.frame = playback.frame;
    requestAnimationFrame(tick);
  };
  Object.assign(api, {
    frames: playback.frames, hasParts, parts: false, playback,
    setFrame: (k) => { playback.playing = false; playback.setFrame(k); },
    setParts: (on) => { document.getElementById('parts').checked = on; onParts(on); },
    setSilhouette: (on) => { for (const v of views) v.setSilhouette(on); },
    setCamera: (cam, w, h) => { for (const v of views) v.setCamera(cam, w, h); },
  });
  requestAnimationFrame(tick);
  status.textContent = `${models.length} file(s), ${playback.frames} frames`;
  api.ready = true;
}

main().catch((e) => {
  api.error = String(e);
  status.textContent = `error: ${e.message}`;
  console.error(e);
});
