// serve.mjs - the viewer page on 127.0.0.1 only: this folder (page, node_modules) at /,
// and DATA_DIR at /data/. COOP/COEP headers so the viewer may use SharedArrayBuffer.
//   node serve.mjs DATA_DIR [PORT]     (PORT 0: any free port; the URL is printed)
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const dataDir = path.resolve(process.argv[2] || '.');
const port = Number(process.argv[3] || 0);
const types = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.json': 'application/json',
                '.ply': 'application/octet-stream', '.splat': 'application/octet-stream', '.png': 'image/png', '.map': 'application/json' };

function resolve(urlPath) {
    const p = decodeURIComponent(urlPath.split('?')[0]);
    const [root, rel] = p.startsWith('/data/') ? [dataDir, p.slice(6)] : [here, p === '/' ? 'index.html' : p.slice(1)];
    const full = path.resolve(root, rel);
    return full === root || full.startsWith(root + path.sep) ? full : null;   // nothing outside the two roots
}

const server = http.createServer((req, res) => {
    const file = resolve(req.url);
    fs.stat(file || '', (err, st) => {
        if (!file || err || !st.isFile()) { res.writeHead(404); res.end('not found'); return; }
        res.writeHead(200, { 'Content-Type': types[path.extname(file)] || 'application/octet-stream', 'Content-Length': st.size,
                             'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp',
                             'Cache-Control': 'no-store' });
        fs.createReadStream(file).pipe(res);
    });
});
server.listen(port, '127.0.0.1', () => {
    console.log(`http://127.0.0.1:${server.address().port}/`);
});
