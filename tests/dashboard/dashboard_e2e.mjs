// End-to-end test of the dashboard in Debian's headless Chromium, driven by playwright-core:
// a real jamflow-server (with a token) and real jamflow-worker processes on a temporary SQLite
// file, a tiny sweep submitted over HTTP, the progress bar watched to 100%, every figure's
// series and points read from the page (the uPlot charts' own data) and compared with the
// submitted grid, a CSV download, hover and keyboard read-outs, the jobs filter, one job's
// profiles, a tiny f_c search's summary and series table against /fc, and a running sweep
// cancelled from the page with the token. Screenshots go to
// --out (CI artifacts). Exit 0 pass, 1 fail, 77 skipped (no Chromium or no playwright-core).
// Usage: node dashboard_e2e.mjs --server BIN --worker BIN --web DIR --out DIR [--chromium BIN]
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { createRequire } from 'node:module';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { execFileSync } from 'node:child_process';

const k_skip = 77;
// Seconds of compute on an idle 2-core host; generous for a loaded host and the sanitizer build.
const k_compute_ms = 240000;
const args = Object.fromEntries(process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []));
for (const key of ['server', 'worker', 'web', 'out']) {
  if (!args[key]) { console.error(`missing --${key}`); process.exit(2); }
}
const chromiumPath = args.chromium ?? '/usr/bin/chromium';
if (!existsSync(chromiumPath)) {
  console.log(`SKIP: no Chromium at ${chromiumPath} (scripts/install-deps installs Debian's chromium)`);
  process.exit(k_skip);
}
let chromium;
try {
  ({ chromium } = createRequire(resolve(args.web, 'package.json'))('playwright-core'));
} catch (e) {
  console.log(`SKIP: playwright-core is not installed in ${args.web} (run npm ci there): ${e.message}`);
  process.exit(k_skip);
}
const chromiumVersion = execFileSync(chromiumPath, ['--version'], { encoding: 'utf8' }).trim();
console.log(`browser: ${chromiumVersion}`);

const started = Date.now();
const elapsed = () => `${((Date.now() - started) / 1000).toFixed(1)} s`;
const log = (text) => console.log(`[${elapsed()}] ${text}`);
mkdirSync(args.out, { recursive: true });
const work = mkdtempSync(join(tmpdir(), 'jamflow-dashboard-'));
const token = 'dashboard-test-token';
writeFileSync(join(work, 'token'), `${token}\n`);
const children = [];
const problems = [];

function start(bin, argv, name) {
  const child = spawn(bin, argv, { stdio: ['ignore', 'pipe', 'pipe'] });
  child.output = '';
  child.stdout.on('data', (d) => { child.output += d; });
  child.stderr.on('data', (d) => { child.output += d; });
  child.name = name;
  children.push(child);
  return child;
}

async function stopAll() {
  for (const child of children.reverse()) {
    if (child.exitCode !== null || child.signalCode !== null) continue;
    child.kill('SIGTERM');
    await Promise.race([new Promise((r) => child.once('exit', r)), new Promise((r) => setTimeout(r, 10000))]);
    if (child.exitCode === null && child.signalCode === null) child.kill('SIGKILL');
  }
}

async function until(what, test, timeoutMs, periodMs = 250) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const value = await test();
    if (value) return value;
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
    await new Promise((r) => setTimeout(r, periodMs));
  }
}

async function api(base, method, path, body) {
  const headers = { 'Content-Type': 'application/json', Authorization: `Bearer ${token}` };
  const res = await fetch(base + path, { method, headers, body: body ? JSON.stringify(body) : undefined });
  const json = await res.json();
  if (!res.ok) throw new Error(`${method} ${path}: ${res.status} ${JSON.stringify(json)}`);
  return json;
}

// The tiny sweep: 3 packing fractions x 1 channel x (f = 0 and 3 forces), seconds of compute.
const grid = { phi0: [0.8, 0.84, 0.88], H: [10], f: [0, 1e-4, 1e-3, 1e-2] };
const tiny = { name: 'dashboard e2e', ...grid, defaults: { L: 20, prep_time: 20, stop: { rule: 'fixed', time: 100 } } };
// A tiny f50 search: f_c over fresh seeds to a coarse ci, at most 16 runs.
const tinyF50 = { name: 'dashboard e2e f50', phi0: [0.88], H: [10], defaults: { L: 20, prep_time: 20 },
  fc_search: { ci: 0.3, max_jobs: 16 } };
// The sweep to cancel: long enough to be running when the page cancels it.
const long = { name: 'to cancel', phi0: [0.82], H: [20], f: [1e-3, 2e-3, 3e-3, 4e-3], defaults: { L: 40, prep_time: 20, stop: { rule: 'fixed', time: 50000 }, max_time: 50000 } };

async function figures(page) {
  return page.$$eval('figure.plot', (nodes) => nodes.map((n) => ({
    id: n.dataset.plot, series: Number(n.dataset.series), points: Number(n.dataset.points),
    labels: JSON.parse(n.dataset.labels), title: n.querySelector('h3').textContent,
    axes: (n.chart?.axes ?? []).map((a) => a.label ?? ''),
    chartPoints: n.chart ? n.chart.data.slice(1).reduce((sum, col) => sum + col.filter((v) => v != null).length, 0) : 0,
    json: [...n.querySelectorAll('a.json')].map((a) => a.getAttribute('href')),
    canvas: Boolean(n.querySelector('canvas')),
  })));
}

let browser;
let page;
let failed = false;
try {
  const server = start(args.server, ['--db', join(work, 'jamflow.db'), '--data', join(work, 'data'), '--port', '0', '--token-file', join(work, 'token')], 'server');
  const base = await until('the server address', () => server.output.match(/listening on (http:\/\/[^\s]+)/)?.[1], 15000, 50);
  log(`server at ${base}`);

  const page0 = await fetch(`${base}/`);
  const csp = page0.headers.get('content-security-policy') ?? '';
  assert.match(page0.headers.get('content-type'), /^text\/html/);
  assert.match(csp, /script-src 'self'/);
  assert.doesNotMatch(csp, /unsafe-inline|unsafe-eval/);
  assert.equal(page0.headers.get('x-content-type-options'), 'nosniff');
  const html = await page0.text();
  assert.doesNotMatch(html, /<script(?![^>]*\bsrc=)[^>]*>/, 'no inline script in the page');
  assert.match((await fetch(`${base}/dashboard/app.js`)).headers.get('content-type'), /^text\/javascript/);
  assert.equal((await fetch(`${base}/dashboard/nothing.js`)).status, 404);

  const tinyId = (await api(base, 'POST', '/v1/sweeps', tiny)).id;
  log(`submitted sweep ${tinyId}`);

  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
    env: { ...process.env, XDG_CONFIG_HOME: join(work, 'xdg'), XDG_CACHE_HOME: join(work, 'xdg-cache') },
  });
  log(`browser ${browser.version()} started`);
  const context = await browser.newContext({ viewport: { width: 1280, height: 900 }, acceptDownloads: true });
  page = await context.newPage();
  // The one refusal the test provokes on purpose (the cancel without a token) is not a problem.
  const expected = /Failed to load resource: the server responded with a status of 401/;
  page.on('console', (m) => {
    if ((m.type() === 'error' || m.type() === 'warning') && !expected.test(m.text())) problems.push(`console ${m.type()}: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('dialog', (d) => d.accept());

  // The list: the sweep's progress bar reaches 100% while the workers run.
  await page.goto(`${base}/`);
  log('the list page is loaded');
  const row = page.locator(`tr[data-sweep="${tinyId}"]`);
  await row.waitFor({ timeout: 10000 });
  log('the sweep is listed');
  // Workers start once the page shows the sweep queued, so the bar is seen moving from 0.
  assert.equal(Number(await row.locator('progress').getAttribute('value')), 0);
  start(args.worker, ['work', '--db', join(work, 'jamflow.db'), '--data', join(work, 'data'), '--procs', '2', '--lease-seconds', '4', '--poll-seconds', '0.2'], 'workers');
  const seen = new Set();
  await until('the progress bar at 100%', async () => {
    const value = Number(await row.locator('progress').getAttribute('value'));
    seen.add(value);
    return value >= 1;
  }, k_compute_ms, 500);
  log(`progress values seen on the list: ${[...seen].sort().map((v) => v.toFixed(2)).join(' ')}`);
  assert.ok(seen.has(0) && seen.size >= 2, 'the bar moved from 0 to 100%');
  assert.equal(await row.getAttribute('data-state'), 'done');
  await page.screenshot({ path: join(args.out, 'dashboard-sweeps.png') });

  // The sweep page: every figure drawn with the series and points of the submitted grid.
  await row.locator('a').first().click();
  await page.waitForSelector('main[data-finished="true"]', { timeout: 20000 });
  await page.waitForSelector('figure[data-plot="bracket"]');
  const drawn = Object.fromEntries((await figures(page)).map((f) => [f.id, f]));
  const pairs = grid.phi0.length * grid.H.length;
  const forced = grid.f.filter((f) => f > 0).length;
  console.log(JSON.stringify(Object.values(drawn).map(({ id, series, points }) => ({ id, series, points }))));
  for (const id of ['flux', 'pressure', 'fc', 'fc-collapse', 'flux-collapse', 'bracket']) {
    const f = drawn[id];
    assert.ok(f, `figure ${id} is on the page`);
    assert.ok(f.canvas, `figure ${id} has a chart`);
    assert.ok(f.series >= 1 && f.points >= 1, `figure ${id} has series and points (${f.series}, ${f.points})`);
    assert.equal(f.axes.length, 2, `figure ${id} labels both axes`);
    assert.ok(f.axes.every((a) => a.length > 0));
    assert.ok(f.chartPoints >= f.points, `figure ${id}: data-points matches the chart's data`);
    assert.ok(f.json.length >= 1, `figure ${id} links its JSON`);
  }
  assert.equal(drawn.flux.series, pairs, 'Q(f): one series per (phi0, H)');
  assert.equal(drawn.bracket.series, pairs, 'bracket: one series per (phi0, H)');
  assert.equal(drawn.pressure.series, grid.H.length, 'P(phi0): one series per H');
  assert.equal(drawn.pressure.points, pairs, 'P(phi0): one point per f = 0 job');
  assert.equal(drawn.bracket.points, pairs * forced, 'bracket: one step per forced job');
  assert.match(drawn.flux.axes.join(' '), /\[/, 'axes carry units');
  const fluxAnswer = await api(base, 'GET', `/v1/sweeps/${tinyId}/flux`);
  const positive = fluxAnswer.series.flatMap((s) => s.points).filter((p) => p.Q > 0).length;
  assert.equal(drawn.flux.points, positive, 'Q(f) draws every point with Q > 0 (log axis)');
  const thresholdLegend = await page.locator('#plot-flux .u-legend').textContent();
  assert.match(thresholdLegend, /Q_th/, 'the Q_th line is in the legend');
  for (const label of drawn.flux.labels) assert.match(label, /φ0 = .*H = /);
  for (const id of ['fc-collapse', 'flux-collapse']) {
    assert.match(await page.locator(`#plot-${id} .note`).textContent(), /collapse quality/);
  }
  assert.match(await page.locator('#plot-pressure .note').textContent(), /φc = /);

  // Hover read-out: the legend shows the values under the mouse; arrow keys do the same.
  const chart = page.locator('#plot-flux .u-over');
  const box = await chart.boundingBox();
  await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.5);
  await page.mouse.move(box.x + box.width * 0.6, box.y + box.height * 0.4);
  const hoverX = await page.locator('#plot-flux .u-legend .u-series').first().locator('.u-value').textContent();
  assert.notEqual(hoverX.trim(), '–', 'hovering reads out x');
  await page.mouse.move(0, 0);
  await page.locator('#plot-pressure .chart').focus();
  await page.keyboard.press('ArrowRight');
  await page.keyboard.press('ArrowRight');
  const keyValues = await page.locator('#plot-pressure .u-legend .u-value').allTextContents();
  assert.ok(keyValues.filter((v) => v.trim() !== '–' && v.trim() !== '').length >= 2, `arrow keys read out a point (${keyValues})`);

  // CSV download of the Q(f) figure: one line per point (unstable and Q <= 0 ones included).
  const [download] = await Promise.all([page.waitForEvent('download'), page.locator('#plot-flux button.csv').click()]);
  const csv = readFileSync(await download.path(), 'utf8').trim().split('\n');
  assert.equal(csv[0], 'series,f,Q,Q_low,Q_high');
  const flowing = fluxAnswer.series.flatMap((s) => s.points).length;
  assert.equal(csv.filter((l) => !l.startsWith('"Q_th')).length - 1, flowing, 'the CSV holds every point of the figure');
  // The JSON link answers JSON.
  const jsonHref = drawn['fc-collapse'].json[0];
  assert.equal((await fetch(base + jsonHref)).status, 200);

  // Jobs table: every job, then only done ones.
  const allRows = await page.locator('table.jobs tbody tr').count();
  assert.equal(allRows, pairs * grid.f.length);
  await page.selectOption('#state-filter', 'done');
  await until('the done filter', async () => (await page.locator('table.jobs tbody tr').evaluateAll((rows) => rows.every((r) => r.dataset.state === 'done'))), 5000);
  await page.selectOption('#state-filter', 'failed');
  await until('the failed filter', async () => (await page.locator('table.jobs tbody tr').count()) === 0 &&
    /0 jobs failed/.test(await page.locator('#jobs-status').textContent()), 5000).catch(async (e) => {
    throw new Error(`${e.message}: ${await page.locator('#jobs-status').textContent()}, ${await page.locator('table.jobs tbody tr').count()} rows`);
  });
  await page.selectOption('#state-filter', '');
  await until('all jobs again', async () => (await page.locator('table.jobs tbody tr').count()) === allRows, 5000);
  await page.screenshot({ path: join(args.out, 'dashboard-sweep.png'), fullPage: true });

  // Keyboard: the charts and links are reachable with Tab.
  const focusable = await page.$$eval('.chart[tabindex="0"]', (n) => n.length);
  assert.ok(focusable >= 6, 'every drawn chart takes the keyboard focus');

  // One forced job's profiles.
  const jobRow = page.locator('table.jobs tbody tr').filter({ has: page.locator('td:nth-child(5)', { hasText: '0.01' }) }).first();
  const jobId = await jobRow.getAttribute('data-job');
  await jobRow.locator('a').click();
  await page.waitForSelector('figure[data-plot="shear-stress"]', { timeout: 10000 });
  const profiles = Object.fromEntries((await figures(page)).map((f) => [f.id, f]));
  const job = await api(base, 'GET', `/v1/jobs/${jobId}`);
  const bins = job.result.velocity_profile.z.length;
  for (const id of ['velocity', 'packing', 'shear-stress', 'pressure-profile']) {
    assert.ok(profiles[id], `profile ${id} drawn`);
    assert.equal(profiles[id].points % bins, 0, `profile ${id}: whole profiles of ${bins} bins`);
    assert.ok(profiles[id].points >= bins, `profile ${id} has its ${bins} bins`);
  }
  assert.equal(profiles['shear-stress'].series, 3, 'sigma(z) with its contact and kinetic parts');
  if (job.result.flux_trace) assert.ok(profiles['flux-trace']?.points > 0, 'the Q(t) trace is drawn');
  log(`job ${jobId}: ${Object.keys(profiles).join(', ')}`);
  await page.screenshot({ path: join(args.out, 'dashboard-job.png'), fullPage: true });

  // A narrow window: one column, no horizontal scrolling of the page.
  await page.setViewportSize({ width: 420, height: 900 });
  await page.goto(`${base}/#/sweep/${tinyId}`);
  await page.waitForSelector('main[data-finished="true"]', { timeout: 10000 });
  await page.waitForSelector('figure[data-plot="flux"] canvas');
  const overflow = await page.evaluate(() => document.documentElement.scrollWidth - document.documentElement.clientWidth);
  assert.ok(overflow <= 1, `the narrow page does not scroll sideways (${overflow} px)`);
  await page.screenshot({ path: join(args.out, 'dashboard-narrow.png') });
  await page.setViewportSize({ width: 1280, height: 900 });

  // An f50 search: its table says f_c with its interval as /fc has it, and its figure draws every
  // answered run's side (one point each) beside the fitted band.
  const f50Id = (await api(base, 'POST', '/v1/sweeps', tinyF50)).id;
  await page.goto(`${base}/#/sweep/${f50Id}`);
  await page.locator('.search h2', { hasText: /f_c search: (converged|stopped)/ }).waitFor({ timeout: k_compute_ms });
  await page.waitForSelector('main[data-finished="true"]', { timeout: 20000 });
  const f50 = (await api(base, 'GET', `/v1/sweeps/${f50Id}/fc`)).search;
  const close = (text, value) => Math.abs(Number(text) - value) <= 1e-3 * Math.abs(value);
  assert.equal(f50.method, 'f50');
  assert.match(await page.locator('.search p').first().textContent(), new RegExp(`half-width of ${tinyF50.fc_search.ci};.*; ${f50.jobs_used} jobs used\\.`));
  const f50Cells = await page.locator('table.search-series tbody tr').evaluateAll((rows) => rows.map((r) => [...r.cells].map((c) => c.textContent)));
  assert.equal(f50Cells.length, f50.series.length, 'one table row per f50 series');
  f50.series.forEach((s, i) => {
    const [phi0, H, state, , interval, , , runs, seeds, jobs] = f50Cells[i];
    assert.equal(Number(phi0), s.phi0);
    assert.equal(Number(H), s.H);
    assert.equal(state, s.state);
    assert.ok(s.f_c > 0 && s.ci_low < s.f_c && s.f_c < s.ci_high, `f50 series ${i} has an interval around f_c`);
    const [fc, lo, hi, open] = interval.match(/^(\S+) \[(\S+), (\S+)\]( \(open\))?$/)?.slice(1) ?? [];
    assert.ok(close(fc, s.f_c) && close(lo, s.ci_low) && close(hi, s.ci_high), `f50 series ${i}: the page's ${interval} is /fc's ${s.f_c} [${s.ci_low}, ${s.ci_high}]`);
    assert.equal(Boolean(open), !s.bounded);
    assert.equal(Number(runs), s.runs);
    assert.equal(Number(seeds), s.seeds);
    assert.equal(Number(jobs), s.jobs);
  });
  const sidesFigure = (await figures(page)).find((f) => f.id === 'f50');
  assert.ok(sidesFigure, 'an f50 search draws its runs\' sides');
  const answeredRuns = f50.series.reduce((n, s) => n + s.samples.filter((r) => r.side !== null).length, 0);
  assert.ok(sidesFigure.points >= answeredRuns, `the sides figure holds every answered run (${sidesFigure.points} >= ${answeredRuns})`);
  log(`f50 search ${f50Id}: ${f50Cells.map((c) => c.join(' | ')).join('; ')}`);
  await page.screenshot({ path: join(args.out, 'dashboard-f50.png'), fullPage: true });

  // Cancel a running sweep from its page: refused without the token, done with it.
  const longId = (await api(base, 'POST', '/v1/sweeps', long)).id;
  await page.goto(`${base}/#/sweep/${longId}`);
  await until('a running job of the long sweep', async () => (await api(base, 'GET', `/v1/sweeps/${longId}`)).counts.running > 0, 60000);
  await page.locator('#cancel').click();
  await page.locator('.cancel-status', { hasText: 'needs the API token' }).waitFor({ timeout: 5000 });
  await page.fill('#token', token);
  await page.click('#token-form button');
  assert.equal(await page.evaluate(() => sessionStorage.getItem('jamflow.token')), token);
  await page.locator('#cancel').click();
  await page.locator('.cancel-status', { hasText: 'cancelled' }).waitFor({ timeout: 5000 });
  await until('the long sweep stopped', async () => {
    const s = await api(base, 'GET', `/v1/sweeps/${longId}`);
    return s.cancelled_at && s.counts.running === 0 && s.counts.queued === 0;
  }, 60000);
  await page.waitForSelector('.summary[data-state="cancelled"]', { timeout: 20000 });
  log(`sweep ${longId} cancelled from the page`);
  await page.screenshot({ path: join(args.out, 'dashboard-cancelled.png') });

  assert.deepEqual(problems, [], 'no console errors, CSP violations or page errors');
  log('passed');
} catch (e) {
  failed = true;
  console.error(`FAILED: ${e.stack ?? e}`);
  if (page) {
    await page.screenshot({ path: join(args.out, 'dashboard-failure.png'), fullPage: true }).catch(() => {});
    console.error(`console and page errors: ${JSON.stringify(problems)}`);
    console.error(`page text at the failure:\n${(await page.locator('main').innerText().catch(() => '')).slice(0, 3000)}`);
  }
  for (const child of children) console.error(`--- ${child.name} output (last 3000 chars):\n${child.output.slice(-3000)}`);
} finally {
  await browser?.close().catch(() => {});
  await stopAll();
  rmSync(work, { recursive: true, force: true });
}
console.log(failed ? '0 passed, 1 failed' : '1 passed, 0 failed');
process.exit(failed ? 1 : 0);
