// viewer.js - opens an exported model (PLY or .splat) in @mkkellogg/gaussian-splats-3d at
// one of the scene's cameras (cameras.json from `export-ply --cameras`).
//   ?model=/data/model.ply&cameras=/data/cameras.json&cam=NAME|INDEX&fixed=1&sh=2
// The camera is the scene's pinhole camera exactly: the projection matrix from fx, fy, cx,
// cy and the image size, the pose from the world->camera (R, t) of COLMAP/OpenCV (x right,
// y down, z forward) turned into three.js's (x right, y up, looking down -Z). fixed=1 (the
// compatibility test) renders that one view and sets window.tgDone; otherwise orbit
// controls start there. The canvas is the camera's image size, or the window for viewing.
import * as THREE from 'three';
import * as GS from '@mkkellogg/gaussian-splats-3d';

const q = new URLSearchParams(location.search);
const info = document.getElementById('info');
const fail = (msg) => { window.tgError = String(msg); info.textContent = 'error: ' + msg; throw new Error(msg); };

function pickCamera(cams, key) {
    if (key === null) return cams.find(c => c.split === 'test') || cams[0];
    const byName = cams.find(c => c.img_name === key);
    if (byName) return byName;
    const i = Number(key);
    if (Number.isInteger(i) && i >= 0 && i < cams.length) return cams[i];
    fail(`no camera '${key}'`);
}

// world->camera (OpenCV) -> three.js camera pose; returns position and quaternion
function poseFromCamera(c) {
    const Rc2w = c.rotation;                    // rows of the camera->world rotation
    // three.js camera axes in world: x = Rc2w[:,0], y = -Rc2w[:,1], z = -Rc2w[:,2]
    const m = new THREE.Matrix4().set(
        Rc2w[0][0], -Rc2w[0][1], -Rc2w[0][2], c.position[0],
        Rc2w[1][0], -Rc2w[1][1], -Rc2w[1][2], c.position[1],
        Rc2w[2][0], -Rc2w[2][1], -Rc2w[2][2], c.position[2],
        0, 0, 0, 1);
    const p = new THREE.Vector3(), r = new THREE.Quaternion(), s = new THREE.Vector3();
    m.decompose(p, r, s);
    return { position: p, quaternion: r, matrix: m };
}

// OpenGL projection of a pinhole camera (pixel x = fx X/Z + cx, y down), near/far planes n, f
function projection(c, w, h, n, f) {
    const sx = w / c.width, sy = h / c.height;   // the canvas may be scaled from the image size
    const fx = c.fx * sx, fy = c.fy * sy, cx = c.cx * sx, cy = c.cy * sy;
    return new THREE.Matrix4().set(
        2 * fx / w, 0, 1 - 2 * cx / w, 0,
        0, 2 * fy / h, 2 * cy / h - 1, 0,
        0, 0, -(f + n) / (f - n), -2 * f * n / (f - n),
        0, 0, -1, 0);
}

async function main() {
    const model = q.get('model'), camsUrl = q.get('cameras');
    if (!model || !camsUrl) fail('need ?model=...&cameras=...');
    const fixed = q.get('fixed') === '1';
    const cams = await (await fetch(camsUrl)).json();
    const c = pickCamera(cams, q.get('cam'));
    const w = fixed ? c.width : window.innerWidth, h = fixed ? c.height : window.innerHeight;
    const near = 0.2, far = 1000;

    const renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true, alpha: false });
    renderer.setPixelRatio(1);
    renderer.setSize(w, h);
    renderer.setClearColor(0x000000, 1);
    document.body.appendChild(renderer.domElement);

    const camera = new THREE.PerspectiveCamera(60, w / h, near, far);
    const P = projection(c, w, h, near, far);
    // the viewer calls updateProjectionMatrix on resizes: keep the scene's intrinsics
    camera.updateProjectionMatrix = function () {
        const s = renderer.domElement;
        this.projectionMatrix.copy(projection(c, s.width, s.height, near, far));
        this.projectionMatrixInverse.copy(this.projectionMatrix).invert();
    };
    camera.projectionMatrix.copy(P);
    camera.projectionMatrixInverse.copy(P).invert();
    const pose = poseFromCamera(c);
    camera.position.copy(pose.position);
    camera.quaternion.copy(pose.quaternion);
    camera.up.set(pose.matrix.elements[4], pose.matrix.elements[5], pose.matrix.elements[6]);   // three.js +Y of the camera
    camera.updateMatrixWorld(true);

    const viewer = new GS.Viewer({
        renderer, camera, selfDrivenMode: false, useBuiltInControls: false,
        sharedMemoryForWorkers: false, gpuAcceleratedSort: false, integerBasedSort: false,
        renderMode: GS.RenderMode.OnChange, sceneRevealMode: GS.SceneRevealMode.Instant,
        sphericalHarmonicsDegree: Number(q.get('sh') || 2), antialiased: false, kernel2DSize: 0.3,
        dynamicScene: false, logLevel: GS.LogLevel.None,
    });
    const t0 = performance.now();
    const format = model.endsWith('.splat') ? GS.SceneFormat.Splat : GS.SceneFormat.Ply;
    await viewer.addSplatScene(model, { format, showLoadingUI: false, progressiveLoad: false, splatAlphaRemovalThreshold: 1 });
    info.textContent = `${c.img_name}  ${viewer.getSplatMesh().getSplatCount()} splats`;

    let controls = null;
    if (!fixed) {
        const { OrbitControls } = await import('/node_modules/three/examples/jsm/controls/OrbitControls.js');
        controls = new OrbitControls(camera, renderer.domElement);
        // orbit about the point 'depth' ahead, the median distance of the cameras to the origin of the model
        const fwd = new THREE.Vector3(0, 0, -1).applyQuaternion(camera.quaternion);
        controls.target.copy(camera.position).addScaledVector(fwd, Number(q.get('depth') || 4));
        controls.update();
    }
    // draw until the first sort has finished and a frame was rendered after it
    let frames = 0, sortsSeen = 0;
    const tick = () => {
        if (controls) controls.update();
        viewer.update();
        viewer.render();
        if (!viewer.sortRunning && viewer.splatRenderReady) sortsSeen++;
        if (fixed && sortsSeen >= 3 && !window.tgDone) {
            window.tgDone = { ms: performance.now() - t0, splats: viewer.getSplatMesh().getSplatCount(), camera: c.img_name, w, h };
            info.textContent = '';
            viewer.render();
            return;
        }
        frames++;
        requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
}
main().catch(e => { window.tgError = String(e && e.stack || e); console.error(e); });
