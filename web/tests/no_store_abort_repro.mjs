// Reproduces the chromium behaviour behind spa view's Cache-Control and the viewer's fetch:
// a body sent in two writes 20 ms apart, read by a stream reader loop (three's FileLoader) under
// Cache-Control: no-store, is reported by playwright as 'requestfailed' (net::ERR_ABORTED) although
// the page read it whole; arrayBuffer() or no-cache is not. Prints the tallies per case.
// usage (from web/): node tests/no_store_abort_repro.mjs
import { createServer } from 'node:http';
import { chromium } from 'playwright-core';
const server = createServer((req, res) => {
  const u = new URL(req.url, 'http://x');
  if (u.pathname !== '/data') return res.end('<html>x</html>');
  const body = Buffer.alloc(Number(u.searchParams.get('size') ?? 11), 65);
  res.writeHead(200, { 'Content-Type': 'application/octet-stream', 'Content-Length': body.length, 'Cache-Control': u.searchParams.get('cache'), Connection: u.searchParams.get('conn') });
  res.write(body.subarray(0, body.length >> 1));
  setTimeout(() => res.end(body.subarray(body.length >> 1)), 20);
}).listen(0, '127.0.0.1');
await new Promise((r) => server.on('listening', r));
const base = `http://127.0.0.1:${server.address().port}/`;
const browser = await chromium.launch({ executablePath: '/usr/bin/chromium', headless: true, args: ['--no-sandbox'] });
const page = await browser.newPage();
const tally = {};
const key = (r) => { const q = new URL(r.url()).searchParams; return `${q.get('m')} ${q.get('cache')} ${q.get('conn')} ${q.get('size')}`; };
page.on('requestfailed', (r) => { if (r.url().includes('/data')) (tally[key(r)] ??= { failed: 0, finished: 0 }).failed++; });
page.on('requestfinished', (r) => { if (r.url().includes('/data')) (tally[key(r)] ??= { failed: 0, finished: 0 }).finished++; });
await page.goto(base);
for (let i = 0; i < 5; i++)
  for (const size of [11, 1000000])
  for (const conn of ['keep-alive', 'close'])
  for (const cache of ['no-store', 'no-cache'])
    for (const m of ['reader', 'buffer'])
      await page.evaluate(async (q) => {
        const res = await fetch(`data?${q}`);
        if (q.includes('buffer')) return (await res.arrayBuffer()).byteLength;
        const reader = res.body.getReader(); let bytes = 0;
        for (;;) { const { done, value } = await reader.read(); if (done) break; bytes += value.byteLength; }
        return bytes;
      }, `m=${m}&cache=${cache}&conn=${conn}&size=${size}&i=${i}`);
await new Promise((r) => setTimeout(r, 500));
console.log(tally);
await browser.close(); server.close();
