// The dashboard in a real browser: Debian's Chromium driven by playwright-core.
// Starts the real server (target/release/remora, or $REMORA_BIN) on an
// ephemeral port with a fresh database, then: creates a study through the
// form and watches it finish, checks the ANOVA table against the API, the
// contour plot and the run page; the form's field errors (from the page's
// check and from the API's problem+json); the list's live updates and a
// cancelled study. Screenshots go to target/dashboard/.
//
//   cd tests/browser && npm ci && node dashboard.test.mjs
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const root = resolve(here, '..', '..');
const bin = process.env.REMORA_BIN || join(root, 'target', 'release', 'remora');
const shots = join(root, 'target', 'dashboard');
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';
mkdirSync(shots, { recursive: true });

let browser, base;
const servers = [];

// Starts `remora serve` on a free port with a fresh database; resolves to its URL.
async function startServer(env = {}) {
  const dir = mkdtempSync(join(tmpdir(), 'remora-dash-'));
  const log = [];
  const child = spawn(bin, ['serve', '--bind', '127.0.0.1:0', '--db', join(dir, 'remora.db'), '--workers', '2', '--threads', '1'], {
    stdio: ['ignore', 'pipe', 'pipe'],
    env: { ...process.env, REMORA_API_TOKEN: '', ...env },
  });
  servers.push({ child, dir });
  return new Promise((ok, fail) => {
    const t = setTimeout(() => fail(new Error(`the server did not start:\n${log.join('')}`)), 30000);
    child.stdout.on('data', (d) => {
      log.push(String(d));
      const m = String(d).match(/listening on (http:\/\/[0-9.:]+)/);
      if (m) { clearTimeout(t); ok(m[1]); }
    });
    child.stderr.on('data', (d) => log.push(String(d)));
    child.on('exit', (c) => fail(new Error(`the server exited (${c}):\n${log.join('')}`)));
  });
}

before(async () => {
  base = await startServer();
  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic', '--no-first-run',
      '--disable-component-update', '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
});

after(async () => {
  await browser?.close();
  for (const { child, dir } of servers) {
    child.kill('SIGTERM');
    rmSync(dir, { recursive: true, force: true });
  }
});

const apiGet = async (path, at = base) => {
  const r = await fetch(at + path);
  assert.ok(r.ok, `${path}: ${r.status}`);
  return r.json();
};

async function newPage() {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  // the API's 4xx answers are part of the page's flow (a 409 "not finished
  // yet", a 422 shown beside its field); a 5xx or a missing asset is not
  page.on('console', (m) => {
    if (m.type() === 'error' && !/WebGL|GPU|swiftshader|Failed to load resource/i.test(m.text())) errors.push(m.text());
  });
  page.on('response', (r) => {
    const path = new URL(r.url()).pathname;
    if (r.status() >= 500 || (r.status() >= 400 && !path.startsWith('/api/'))) errors.push(`${r.status()} ${r.url()}`);
  });
  page.errors = errors;
  return page;
}

const close = (a, b, rel = 1e-12) => Math.abs(a - b) <= rel * Math.max(Math.abs(a), Math.abs(b), 1e-300);

test('a pull-off study created through the form runs to the end and its analysis matches the API', async () => {
  const page = await newPage();
  await page.goto(`${base}/#/new`);
  await page.waitForSelector('#study-form');
  // the first template is the pull-off study: three factors, a BBD with 3 centre points
  assert.equal(await page.locator('#factors tr').count(), 3);
  await page.fill('#name', 'pull-off from the browser');
  await page.screenshot({ path: join(shots, 'new-study.png'), fullPage: true });
  await page.click('#submit');
  await page.waitForURL(/#\/studies\/[0-9a-f-]+$/);
  const id = page.url().split('/').pop();
  // live progress until the study and its confirmation run are done
  await page.waitForSelector('#study-head [data-status="succeeded"]', { timeout: 120000 });
  await page.waitForSelector('#anova tbody tr', { timeout: 60000 });
  const study = await apiGet(`/api/v1/studies/${id}`);
  assert.equal(study.status, 'succeeded');
  assert.equal(await page.locator('#design-table tbody tr').count(), study.runs.length);
  assert.equal(await page.locator('#design-table [data-status="succeeded"]').count(), study.runs.length);

  // the ANOVA table shows the API's numbers, row by row and column by column
  const an = await apiGet(`/api/v1/studies/${id}/analysis?response=${study.responses[0]}`);
  const rows = await page.$$eval('#anova tbody tr', (trs) => trs.map((tr) => ({
    source: tr.dataset.source,
    cells: [...tr.querySelectorAll('td')].slice(1, 6).map((td) => ({ raw: td.dataset.raw, text: td.textContent })),
  })));
  assert.deepEqual(rows.map((r) => r.source), an.anova.map((r) => r.source));
  for (const src of ['Model', 'Residual', 'Lack of Fit', 'Pure Error', 'Cor Total']) assert.ok(rows.some((r) => r.source === src), src);
  an.anova.forEach((a, i) => {
    ['sum_of_squares', 'df', 'mean_square', 'f_value', 'p_value'].forEach((k, j) => {
      const cell = rows[i].cells[j];
      if (a[k] === null) { assert.equal(cell.raw, undefined, `${a.source}.${k}`); return; }
      assert.ok(close(Number(cell.raw), a[k]), `${a.source}.${k}: page ${cell.raw}, API ${a[k]}`);
      if (k !== 'p_value' && k !== 'df') assert.ok(close(Number(cell.text), a[k], 1e-3), `${a.source}.${k} shows ${cell.text} for ${a[k]}`);
    });
  });
  // significant terms are marked
  const sig = await page.$$eval('#anova tr.sig', (trs) => trs.map((t) => t.dataset.source));
  assert.deepEqual(sig, an.anova.filter((r) => r.p_value !== null && r.p_value < 0.05).map((r) => r.source));
  const r2 = await page.$eval('#fit-stats [data-stat="R²"] td', (td) => Number(td.dataset.raw));
  assert.ok(close(r2, an.fit_statistics.r_squared));

  // the contour plot rendered, with every design point drawn on it
  await page.waitForSelector('#plot-contour .contourlayer path');
  const contourPaths = await page.locator('#plot-contour .contourlayer path').count();
  assert.ok(contourPaths > 3, `contour paths: ${contourPaths}`);
  const points = await page.locator('#plot-contour .scatterlayer .point').count();
  assert.equal(points, study.runs.length);
  for (const p of ['#plot-pred-actual', '#plot-resid-order', '#plot-normal', '#plot-boxcox', '#plot-perturbation']) {
    assert.ok(await page.locator(`${p} .main-svg`).count() > 0, `${p} drew`);
  }
  // the optimum and its confirmation run against the prediction interval
  await page.waitForSelector('#solutions tbody tr', { timeout: 60000 });
  await page.waitForSelector('#confirmation tbody tr', { timeout: 60000 });
  const opt = await apiGet(`/api/v1/studies/${id}/optimum`);
  const d = await page.$eval('#solutions tbody tr td:last-child', (td) => Number(td.dataset.raw));
  assert.ok(close(d, opt.solutions[0].desirability));
  await page.screenshot({ path: join(shots, 'study.png'), fullPage: true });

  // a run page: its series, the scalars, the final particles in 3D
  await page.click('#design-table tbody tr:first-child a');
  await page.waitForSelector('#scalars');
  await page.waitForSelector('#series-force_n .main-svg');
  const peak = await page.$$eval('#scalars tr', (trs) => trs.filter((t) => t.querySelector('th').textContent === 'peak_force_n').map((t) => Number(t.querySelector('td').dataset.raw))[0]);
  const first = study.runs.slice().sort((a, b) => a.std_order - b.std_order)[0];
  assert.ok(close(peak, first.results.peak_force_n));
  await page.waitForSelector('#view-3d .plot-container', { timeout: 10000 }).catch(() => {});
  await page.screenshot({ path: join(shots, 'run.png'), fullPage: true });
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('the form shows field errors: an inverted range (checked in the page) and a parameter the API refuses', async () => {
  const before = (await apiGet('/api/v1/studies?limit=1')).total;
  const page = await newPage();
  await page.goto(`${base}/#/new`);
  await page.waitForSelector('#study-form');
  const low = page.locator('[data-field="factors[0].low"]');
  const high = page.locator('[data-field="factors[0].high"]');
  await low.fill('0.005');
  await high.fill('0.001');
  await page.click('#submit');
  const msg = page.locator('#err-factors_0__high');
  await msg.waitFor({ state: 'visible' });
  assert.match(await msg.textContent(), /above low/);
  assert.equal(await high.getAttribute('aria-invalid'), 'true');
  assert.equal(page.url().endsWith('#/new'), true, 'nothing was posted');
  await page.screenshot({ path: join(shots, 'form-error.png') });

  // fixed range, but a parameter the scenario does not have: the API's problem+json lands beside it
  await low.fill('0.001');
  await high.fill('0.003');
  await page.fill('[data-field="factors[0].parameter"]', 'no_such_parameter');
  await page.click('#submit');
  const perr = page.locator('#err-factors_0__parameter');
  await perr.waitFor({ state: 'visible' });
  assert.match(await perr.textContent(), /no_such_parameter/);
  assert.equal(await page.locator('#err-factors_0__high').isVisible(), false, 'the old error is gone');
  assert.equal((await apiGet('/api/v1/studies?limit=1')).total, before, 'no study was stored');
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('the list follows studies live and shows a cancelled study', async () => {
  const page = await newPage();
  await page.goto(`${base}/#/`);
  await page.waitForSelector('#studies', { state: 'attached' });
  // a slow study (the paper's rib study) posted by a script appears without a reload
  const spec = JSON.parse(readFileSync(join(root, 'examples', 'remora-bbd.json'), 'utf8'));
  spec.name = 'rib study to cancel';
  const r = await fetch(`${base}/api/v1/studies`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(spec) });
  assert.equal(r.status, 201);
  const { id } = await r.json();
  const row = page.locator(`tr[data-study="${id}"]`);
  await row.waitFor({ timeout: 15000 });
  await row.locator('[data-status="running"]').waitFor({ timeout: 30000 });
  // cancel it from the page
  await row.getByRole('button', { name: /cancel/i }).click();
  await page.locator(`tr[data-study="${id}"] [data-status="cancelled"]`).waitFor({ timeout: 15000 });
  assert.equal((await apiGet(`/api/v1/studies/${id}`)).status, 'cancelled');
  await page.reload();
  await page.locator(`tr[data-study="${id}"] [data-status="cancelled"]`).waitFor({ timeout: 15000 });
  await page.screenshot({ path: join(shots, 'studies.png') });
  // its page says so too, and the analysis explains why there is none
  await page.click(`tr[data-study="${id}"] a`);
  await page.waitForSelector('#study-head [data-status="cancelled"]');
  await page.waitForSelector('#analysis-note');
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('an unknown study and an unknown page give clear states', async () => {
  const page = await newPage();
  await page.goto(`${base}/#/studies/00000000-0000-0000-0000-000000000000`);
  await page.waitForSelector('[role="alert"]');
  assert.match(await page.textContent('[role="alert"]'), /no study/i);
  await page.goto(`${base}/#/nowhere`);
  await page.waitForSelector('h1:has-text("Not found")');
  await page.close();
});

test('with a token set, the page asks for it once and sends it on mutations', async () => {
  const at = await startServer({ REMORA_API_TOKEN: 's3cret-token' });
  const page = await newPage();
  await page.goto(`${at}/#/new`);
  await page.waitForSelector('#study-form');
  await page.fill('#name', 'guarded study');
  await page.click('#submit');
  // refused with 401: the dialog asks for the token, then the POST is sent again with it
  await page.waitForSelector('#token-dialog[open]');
  await page.fill('#token-input', 's3cret-token');
  await page.click('#token-ok');
  await page.waitForURL(/#\/studies\/[0-9a-f-]+$/);
  const id = page.url().split('/').pop();
  assert.equal((await apiGet(`/api/v1/studies/${id}`, at)).name, 'guarded study');
  // asked once: the next mutation goes through without the dialog
  await page.goto(`${at}/#/new`);
  await page.waitForSelector('#study-form');
  await page.fill('#name', 'second guarded study');
  await page.click('#submit');
  await page.waitForURL((u) => /#\/studies\/[0-9a-f-]+$/.test(u.hash) && !u.hash.endsWith(id));
  assert.equal(await page.locator('#token-dialog[open]').count(), 0);
  assert.equal((await apiGet('/api/v1/studies?limit=10', at)).total, 2);
  assert.deepEqual(page.errors, []);
  await page.close();
});
