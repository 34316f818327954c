// shot.mjs - screenshot of the viewer page at one scene camera, in headless Debian Chromium
// (SwiftShader WebGL2) driven by playwright-core:
//   node shot.mjs DATA_DIR MODEL CAMERA OUT.png [SH]
// MODEL is a file name in DATA_DIR (.ply or .splat), CAMERA a name or index from
// DATA_DIR/cameras.json. Prints one JSON line (load+sort+render ms, splats).
import { chromium } from 'playwright-core';
import { spawn } from 'node:child_process';
import path from 'node:path';
import fs from 'node:fs';
import { fileURLToPath } from 'node:url';

const [dataDir, model, cam, out, sh] = process.argv.slice(2);
if (!out) { console.error('usage: node shot.mjs DATA_DIR MODEL CAMERA OUT.png [SH]'); process.exit(2); }
const here = path.dirname(fileURLToPath(import.meta.url));
const server = spawn(process.execPath, [path.join(here, 'serve.mjs'), dataDir, '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
const url = await new Promise((ok, no) => {
    server.stdout.once('data', d => ok(String(d).trim()));
    server.once('exit', c => no(new Error('server exited ' + c)));
});
let browser, code = 0;
try {
    browser = await chromium.launch({
        executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true,
        args: ['--no-sandbox', '--disable-gpu-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
               '--ignore-gpu-blocklist', '--disable-quic', '--no-first-run', '--disable-background-networking',
               '--disable-component-update', '--disable-sync'],
    });
    const page = await browser.newPage({ viewport: { width: 64, height: 64 }, deviceScaleFactor: 1 });
    page.on('console', m => { if (m.type() === 'error') console.error('page:', m.text()); });
    const cams = JSON.parse(fs.readFileSync(path.join(dataDir, 'cameras.json'), 'utf8'));
    const c = cams.find(x => x.img_name === cam) || cams[Number(cam)];
    if (!c) throw new Error(`no camera '${cam}' in cameras.json`);
    await page.setViewportSize({ width: c.width, height: c.height });
    const q = new URLSearchParams({ model: '/data/' + model, cameras: '/data/cameras.json', cam: c.img_name, fixed: '1', sh: sh || '2' });
    await page.goto(url + '?' + q.toString());
    await page.waitForFunction(() => window.tgDone || window.tgError, null, { timeout: 240000, polling: 200 });
    const err = await page.evaluate(() => window.tgError);
    if (err) throw new Error(err);
    const done = await page.evaluate(() => window.tgDone);
    /* the page's main thread can stay busy drawing a heavy model (the linear-scales negative
     * control under swiftshader on a loaded machine took longer than the 30 s default) */
    await page.locator('canvas').screenshot({ path: out, timeout: 240000 });
    console.log(JSON.stringify({ out, camera: c.img_name, width: c.width, height: c.height, ...done }));
} catch (e) {
    console.error('shot.mjs:', e.message); code = 1;
} finally {
    if (browser) await browser.close();
    server.kill();
}
process.exit(code);
