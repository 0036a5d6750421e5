// Takes the screenshots in docs/dashboard/ from a running server with a finished sweep (the
// demo's): the sweep list, the sweep page with every figure, and one forced job's profiles.
// Usage: node docs_screenshots.mjs --url http://127.0.0.1:PORT --sweep ID --web DIR --out DIR
import { createRequire } from 'node:module';
import { join, resolve } from 'node:path';

const args = Object.fromEntries(process.argv.slice(2).reduce((pairs, a, i, all) => (a.startsWith('--') ? [...pairs, [a.slice(2), all[i + 1]]] : pairs), []));
const { chromium } = createRequire(resolve(args.web, 'package.json'))('playwright-core');
const browser = await chromium.launch({
  executablePath: '/usr/bin/chromium',
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-dev-shm-usage'],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 800 } });
  await page.goto(`${args.url}/`);
  await page.waitForSelector(`tr[data-sweep="${args.sweep}"]`);
  await page.screenshot({ path: join(args.out, 'sweeps.png') });
  await page.goto(`${args.url}/#/sweep/${args.sweep}`);
  await page.waitForSelector('main[data-finished="true"]');
  await page.waitForSelector('figure[data-plot="bracket"] canvas');
  const figures = page.locator('.plots');
  await figures.screenshot({ path: join(args.out, 'figures.png') });
  await page.screenshot({ path: join(args.out, 'sweep.png') });
  const jobs = await page.$$eval('table.jobs tbody tr', (rows) => rows.map((r) => ({ id: r.dataset.job, f: Number(r.children[4].textContent), state: r.dataset.state })));
  const forced = jobs.filter((j) => j.f > 0 && j.state === 'done');
  const job = forced[Math.floor(forced.length / 2)];
  await page.goto(`${args.url}/#/sweep/${args.sweep}/job/${job.id}`);
  await page.waitForSelector('figure[data-plot="pressure-profile"] canvas');
  await page.screenshot({ path: join(args.out, 'job.png'), fullPage: true });
  console.log(`screenshots of sweep ${args.sweep} and job ${job.id} in ${args.out}`);
} finally {
  await browser.close();
}
