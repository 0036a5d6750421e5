// Builds the dashboard's static files from src/: one minified ES module (the app with uPlot),
// one stylesheet, the page and its icon. Usage: node build.mjs OUT_DIR
// The server embeds whatever this writes (server/http/dashboard_assets.cmake).
import { build } from 'esbuild';
import { copyFileSync, mkdirSync, statSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const k_max_script_bytes = 300 * 1024; // the budget for all JavaScript

const here = dirname(fileURLToPath(import.meta.url));
const out = process.argv[2];
if (!out) {
  console.error('usage: node build.mjs OUT_DIR');
  process.exit(2);
}
mkdirSync(out, { recursive: true });

await build({
  entryPoints: [join(here, 'src/main.js')],
  outfile: join(out, 'app.js'),
  bundle: true,
  minify: true,
  format: 'esm',
  target: ['es2020'],
  legalComments: 'eof',
  logLevel: 'warning',
});
await build({
  entryPoints: [join(here, 'src/style.css')],
  outfile: join(out, 'app.css'),
  bundle: true,
  minify: true,
  logLevel: 'warning',
});
for (const name of ['index.html', 'favicon.svg']) copyFileSync(join(here, 'src', name), join(out, name));

const scriptBytes = statSync(join(out, 'app.js')).size;
if (scriptBytes > k_max_script_bytes) {
  console.error(`app.js is ${scriptBytes} bytes, over the budget of ${k_max_script_bytes}`);
  process.exit(1);
}
console.log(`dashboard: app.js ${scriptBytes} bytes, app.css ${statSync(join(out, 'app.css')).size} bytes`);
