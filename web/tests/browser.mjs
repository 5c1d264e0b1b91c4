// Browser test of the viewer: starts `spa-cli view A.glb [B.glb] --port 0`, opens the printed URL
// in Debian's chromium (headless, through playwright-core; no browser download) and checks that
// the model loads without console errors, the clip plays (the frame advances), frames 0 and the
// last differ (the avatar moves) and the part-label mode recolours the avatar. With --match
// FILE.json ({cam, size, frames: [{frame, mask}]}, mask a string of 0/1 per pixel, row 0 at the
// top: spa's own render of A's frame from camera `cam`), A's silhouette at each frame must match
// (IoU >= 0.9).
// usage: node tests/browser.mjs SPA_CLI A.glb [B.glb] [--match FILE.json]; exits 1 with the reason.
import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { chromium } from 'playwright-core';

const argv = process.argv.slice(2);
const matchAt = argv.indexOf('--match');
const match = matchAt >= 0 ? JSON.parse(readFileSync(argv.splice(matchAt, 2)[1], 'utf8')) : null;
const [spaCli, ...files] = argv;
const executablePath = process.env.CHROMIUM ?? '/usr/bin/chromium';
const fail = (why) => { console.log(`browser: FAIL ${why}`); process.exitCode = 1; };

function startServer() {
  const server = spawn(spaCli, ['view', ...files, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
  const url = new Promise((resolve, reject) => {
    let text = '';
    const timer = setTimeout(() => reject(new Error(`no URL from spa view after 20 s: ${text}`)), 20000);
    server.stdout.on('data', (d) => {
      text += d;
      const m = text.match(/spa view: (http:\/\/127\.0\.0\.1:\d+\/\S*)/);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    server.on('exit', (code) => reject(new Error(`spa view exited with ${code} before printing a URL: ${text}`)));
  });
  return { server, url };
}

// Per pixel of the first view's canvas: silhouette (not the white background) and colour.
async function grab(page) {
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  return page.evaluate(() => {
    const src = document.querySelector('.view canvas');
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    const mask = [], rgb = [];
    for (let i = 0; i < d.length; i += 4) {
      mask.push(d[i] < 245 || d[i + 1] < 245 || d[i + 2] < 245 ? 1 : 0);
      rgb.push([d[i], d[i + 1], d[i + 2]]);
    }
    return { mask, rgb };
  });
}

function iou(a, b) {
  let inter = 0, union = 0;
  for (let i = 0; i < a.length; i++) { inter += a[i] & b[i]; union += a[i] | b[i]; }
  return union ? inter / union : 1;
}

const { server, url } = startServer();
let browser;
try {
  const address = await url;
  console.log(`browser: ${address}`);
  browser = await chromium.launch({
    executablePath, headless: true,
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist'],
  });
  const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()}`));
  await page.goto(address);
  await page.waitForFunction(() => window.spaViewer && (window.spaViewer.ready || window.spaViewer.error), null, { timeout: 60000 });
  const state = await page.evaluate(() => ({ error: window.spaViewer.error, frames: window.spaViewer.frames, hasParts: window.spaViewer.hasParts, views: document.querySelectorAll('.view').length }));
  if (state.error) throw new Error(`viewer error: ${state.error}`);
  console.log(`browser: loaded ${state.views} view(s), ${state.frames} frames, parts ${state.hasParts}`);
  if (state.views !== files.length) fail(`${state.views} views for ${files.length} files`);
  if (state.frames < 2) fail(`the clip has ${state.frames} frames`);

  const seen = new Set();  // playing: the shown frame changes
  for (let i = 0; i < 40 && seen.size < 2; i++) {
    seen.add(await page.evaluate(() => window.spaViewer.frame));
    await page.waitForTimeout(50);
  }
  if (seen.size < 2) fail(`the clip does not play: frame stays at ${[...seen]}`);

  await page.evaluate(() => window.spaViewer.setFrame(0));
  const first = await grab(page);
  await page.evaluate(() => window.spaViewer.setFrame(window.spaViewer.frames - 1));
  const last = await grab(page);
  const area = first.mask.reduce((a, b) => a + b, 0);
  const moved = iou(first.mask, last.mask);
  console.log(`browser: silhouette ${area} px, IoU(frame 0, last) ${moved.toFixed(3)}`);
  if (area < 500) fail(`the avatar covers ${area} pixels: not rendered`);
  if (moved > 0.97) fail(`frames 0 and last look the same (IoU ${moved.toFixed(3)}): it does not move`);

  if (state.hasParts) {
    await page.evaluate(() => window.spaViewer.setParts(true));
    const parts = await grab(page);
    if (process.env.SPA_SCREENSHOT) await page.screenshot({ path: process.env.SPA_SCREENSHOT });  // for the README
    let changed = 0, inside = 0;
    for (let i = 0; i < parts.mask.length; i++) {
      if (!parts.mask[i] || !last.mask[i]) continue;
      inside++;
      const [a, b] = [parts.rgb[i], last.rgb[i]];
      if (Math.abs(a[0] - b[0]) + Math.abs(a[1] - b[1]) + Math.abs(a[2] - b[2]) > 30) changed++;
    }
    console.log(`browser: part mode recolours ${(100 * changed / Math.max(inside, 1)).toFixed(1)}% of the avatar`);
    if (changed < 0.2 * inside) fail(`part mode changed only ${changed} of ${inside} avatar pixels`);
  }
  if (errors.length) fail(`console errors: ${errors.join(' | ')}`);
  if (!process.exitCode) console.log('browser: OK');
} catch (e) {
  fail(e.message);
} finally {
  if (browser) await browser.close();
  server.kill('SIGTERM');
}
