// Screenshot of one dashboard page: node shot.mjs URL OUT.png [width]
import { chromium } from 'playwright-core';
const [url, out, width] = process.argv.slice(2);
const b = await chromium.launch({ executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true,
  args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'] });
const p = await b.newPage({ viewport: { width: Number(width || 1280), height: 800 } });
p.on('pageerror', (e) => console.error('pageerror', e.message));
await p.goto(url);
await p.waitForTimeout(Number(process.env.WAIT_MS || 4000));
await p.screenshot({ path: out, fullPage: !process.env.VIEWPORT_ONLY });
await b.close();
