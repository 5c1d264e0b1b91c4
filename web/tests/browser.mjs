// Browser test of the viewer: starts `spa-cli view A.glb [B.glb] --port 0` (or `spa-cli view
// REPORT.html`, the demo's report with the viewer embedded in iframes), opens the printed URL in
// Debian's chromium (headless, through playwright-core; no browser download) and checks, in every
// viewer on the page, that the model loads without console errors, the clip plays (the frame
// advances), frames 0 and the last differ (the avatar moves) and the part-label mode recolours the
// avatar. With --match FILE.json ({cam, size, frames: [{frame, mask}]}, mask a string of 0/1 per
// pixel, row 0 at the top: spa's own render of the first file's frame from camera `cam`), the first
// viewer's silhouette at each of those frames, seen from that camera, must match it (IoU >= 0.9).
// SPA_SCREENSHOT=FILE.png saves the page in part mode; SPA_SCREENSHOT_DIR=DIR saves each matched frame.
// usage: node tests/browser.mjs SPA_CLI (A.glb [B.glb] | REPORT.html) [--match FILE.json]; exits 1 with the reason.
import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

const argv = process.argv.slice(2);
const matchAt = argv.indexOf('--match');
const match = matchAt >= 0 ? JSON.parse(readFileSync(argv.splice(matchAt, 2)[1], 'utf8')) : null;
const [spaCli, ...files] = argv;
const report = files.length === 1 && files[0].endsWith('.html');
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

// Per pixel of the target's first view canvas: silhouette (not the white background) and colour.
// The page sends the RGBA bytes as base64 (a JSON array of a million numbers is slow to pass).
async function grab(target) {
  await target.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  const { width, height, b64 } = await target.evaluate(() => {
    const src = document.querySelector('.view canvas');
    const c = document.createElement('canvas');
    c.width = src.width; c.height = src.height;
    const g = c.getContext('2d');
    g.drawImage(src, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let s = '';
    for (let i = 0; i < d.length; i += 0x8000) s += String.fromCharCode.apply(null, d.subarray(i, i + 0x8000));
    return { width: c.width, height: c.height, b64: btoa(s) };
  });
  const d = Buffer.from(b64, 'base64');
  const mask = new Uint8Array(width * height), rgb = [];
  for (let p = 0, i = 0; p < mask.length; p++, i += 4) {
    mask[p] = d[i] < 245 || d[i + 1] < 245 || d[i + 2] < 245 ? 1 : 0;
    rgb.push([d[i], d[i + 1], d[i + 2]]);
  }
  return { mask, rgb, width, height };
}

function iou(a, b) {
  let inter = 0, union = 0;
  for (let i = 0; i < a.length; i++) { inter += a[i] & b[i]; union += a[i] | b[i]; }
  return union ? inter / union : 1;
}

// The checks every viewer passes: loaded, plays, moves, part mode recolours.
async function checkViewer(target, name, expectViews) {
  await target.waitForFunction(() => window.spaViewer && (window.spaViewer.ready || window.spaViewer.error), null, { timeout: 60000 });
  const state = await target.evaluate(() => ({ error: window.spaViewer.error, frames: window.spaViewer.frames, hasParts: window.spaViewer.hasParts, views: document.querySelectorAll('.view').length }));
  if (state.error) throw new Error(`${name}: viewer error: ${state.error}`);
  console.log(`browser: ${name}: loaded ${state.views} view(s), ${state.frames} frames, parts ${state.hasParts}`);
  if (state.views !== expectViews) fail(`${name}: ${state.views} views for ${expectViews} files`);
  if (state.frames < 2) fail(`${name}: the clip has ${state.frames} frames`);

  const seen = new Set();  // playing: the shown frame changes
  for (let i = 0; i < 40 && seen.size < 2; i++) {
    seen.add(await target.evaluate(() => window.spaViewer.frame));
    await new Promise((r) => setTimeout(r, 50));
  }
  if (seen.size < 2) fail(`${name}: the clip does not play: frame stays at ${[...seen]}`);

  await target.evaluate(() => window.spaViewer.setFrame(0));
  const first = await grab(target);
  await target.evaluate(() => window.spaViewer.setFrame(window.spaViewer.frames - 1));
  const last = await grab(target);
  const area = first.mask.reduce((a, b) => a + b, 0);
  const moved = iou(first.mask, last.mask);
  console.log(`browser: ${name}: silhouette ${area} px, IoU(frame 0, last) ${moved.toFixed(3)}`);
  if (area < 500) fail(`${name}: the avatar covers ${area} pixels: not rendered`);
  if (moved > 0.97) fail(`${name}: frames 0 and last look the same (IoU ${moved.toFixed(3)}): it does not move`);

  if (state.hasParts) {
    await target.evaluate(() => window.spaViewer.setParts(true));
    const parts = await grab(target);
    let changed = 0, inside = 0;
    for (let i = 0; i < parts.mask.length; i++) {
      if (!parts.mask[i] || !last.mask[i]) continue;
      inside++;
      const [a, b] = [parts.rgb[i], last.rgb[i]];
      if (Math.abs(a[0] - b[0]) + Math.abs(a[1] - b[1]) + Math.abs(a[2] - b[2]) > 30) changed++;
    }
    console.log(`browser: ${name}: part mode recolours ${(100 * changed / Math.max(inside, 1)).toFixed(1)}% of the avatar`);
    if (changed < 0.2 * inside) fail(`${name}: part mode changed only ${changed} of ${inside} avatar pixels`);
  }
}

// The first viewer seen from spa's render camera, in silhouette: frame by frame against spa's masks.
async function matchFrames(target, page) {
  const [w, h] = match.size.split('x').map(Number);
  await target.evaluate(({ cam, w, h }) => {
    const c = cam.split(',').map(Number);
    window.spaViewer.setParts(false);
    window.spaViewer.setCamera({ eye: c.slice(0, 3), forward: c.slice(3, 6), up: c.slice(6, 9), fov: c[9] }, w, h);
    window.spaViewer.setSilhouette(true);
  }, { cam: match.cam, w, h });
  for (const { frame, mask } of match.frames) {
    await target.evaluate((k) => window.spaViewer.setFrame(k), frame);
    const got = await grab(target);
    if (got.width !== w || got.height !== h) { fail(`canvas is ${got.width}x${got.height}, expected ${w}x${h}`); continue; }
    const want = Array.from(mask, (ch) => (ch === '1' ? 1 : 0));
    const score = iou(got.mask, want);
    console.log(`browser: frame ${frame} silhouette IoU ${score.toFixed(3)} against spa's render`);
    if (score < 0.9) fail(`frame ${frame}: silhouette IoU ${score.toFixed(3)} < 0.9 against spa's render`);
    if (process.env.SPA_SCREENSHOT_DIR) await page.screenshot({ path: join(process.env.SPA_SCREENSHOT_DIR, `frame${frame}.png`) });
  }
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
  const page = await browser.newPage({ viewport: { width: 1024, height: 768 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  // A request that failed counts unless the same URL was fetched again and arrived: chromium
  // retries a GET whose connection broke, and the viewer only sees the retry.
  const failed = new Map(), arrived = new Set();
  page.on('requestfailed', (r) => failed.set(r.url(), r.failure()?.errorText ?? 'no reason given'));
  page.on('requestfinished', async (r) => { const res = await r.response(); if (res && res.ok()) arrived.add(r.url()); });
  await page.goto(address);
  let targets;
  if (report) {
    const frames = await Promise.all((await page.$$('iframe.viewer')).map((f) => f.contentFrame()));
    if (!frames.length) throw new Error('the report has no embedded viewer (iframe.viewer)');
    targets = frames.map((f, i) => ({ target: f, name: `report viewer ${i + 1}`, views: 1 }));
  } else {
    targets = [{ target: page.mainFrame(), name: 'viewer', views: files.length }];
  }
  for (const t of targets) await checkViewer(t.target, t.name, t.views);
  if (process.env.SPA_SCREENSHOT) {  // for the README: frame 0, part colours
    for (const t of targets) await t.target.evaluate(() => window.spaViewer.setFrame(0));
    await grab(targets[0].target);
    await page.screenshot({ path: process.env.SPA_SCREENSHOT });
  }
  if (match) await matchFrames(targets[0].target, page);
  for (const [u, why] of failed) {
    if (arrived.has(u)) console.log(`browser: ${u} failed once (${why}) and arrived on a retry`);
    else errors.push(`request failed: ${u} (${why})`);
  }
  if (errors.length) fail(`console errors: ${errors.join(' | ')}`);
  if (!process.exitCode) console.log('browser: OK');
} catch (e) {
  fail(e.message);
} finally {
  if (browser) await browser.close();
  server.kill('SIGTERM');
}
