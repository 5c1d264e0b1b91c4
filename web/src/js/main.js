// The viewer page: ?a=URL[&b=URL] loads one .glb, or two side by side on one clock.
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
    setParts: onParts,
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
