// The UR5 and its whiteboard in three.js, driven by the `arm` joint angles through the same DH
// table as the simulation (sim/urdf/ur5.urdf, /work/shared/facts/ur5.md §1.1, UR base frame,
// z up, metres). Links are drawn DH-frame to DH-frame (the d offset along z, then a along x),
// which is exact for the kinematics and simple for the eye.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import type { Board, Vec2, Vec6 } from "./proto";

// Standard DH (a, d, alpha) of the UR5 CB3, m and rad.
export const UR5_DH: readonly { a: number; d: number; alpha: number }[] = [
  { a: 0, d: 0.089159, alpha: Math.PI / 2 },
  { a: -0.425, d: 0, alpha: 0 },
  { a: -0.39225, d: 0, alpha: 0 },
  { a: 0, d: 0.10915, alpha: Math.PI / 2 },
  { a: 0, d: 0.09465, alpha: -Math.PI / 2 },
  { a: 0, d: 0.0823, alpha: 0 },
];

// Frames T_0..T_6 (T_0 = identity) for joint angles q (rad): A_i = Rz(q) Tz(d) Tx(a) Rx(alpha).
export function dhFrames(q: readonly number[]): THREE.Matrix4[] {
  const out = [new THREE.Matrix4()];
  let T = new THREE.Matrix4();
  UR5_DH.forEach((p, i) => {
    const th = q[i] ?? 0;
    const ct = Math.cos(th), st = Math.sin(th), ca = Math.cos(p.alpha), sa = Math.sin(p.alpha);
    const A = new THREE.Matrix4().set(
      ct, -st * ca, st * sa, p.a * ct,
      st, ct * ca, -ct * sa, p.a * st,
      0, sa, ca, p.d,
      0, 0, 0, 1,
    );
    T = T.clone().multiply(A);
    out.push(T);
  });
  return out;
}

// Screen point (workspace px) -> board point (base frame, m), method.md §7: robot x from screen
// y and robot y from screen x, both negated (x_max at the top edge, y_max at the left edge).
export function screenToBoard(p: Vec2, board: Board, wsW = 1060, wsH = 620): [number, number] {
  const x = board.x_max_m - (p[1] / wsH) * (board.x_max_m - board.x_min_m);
  const y = board.y_max_m - (p[0] / wsW) * (board.y_max_m - board.y_min_m);
  return [x, y];
}

const LINK_R = 0.035;

function webglInfo(): { available: boolean; software: boolean } {
  try {
    const c = document.createElement("canvas");
    const gl = (c.getContext("webgl2") ?? c.getContext("webgl")) as WebGLRenderingContext | null;
    if (!gl) return { available: false, software: false };
    const ext = gl.getExtension("WEBGL_debug_renderer_info");
    const name = String(ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
    gl.getExtension("WEBGL_lose_context")?.loseContext();
    return { available: true, software: /swiftshader|llvmpipe|software/i.test(name) };
  } catch {
    return { available: false, software: false };
  }
}

export class ArmView {
  readonly el: HTMLElement;
  updates = 0;
  q: number[] = [0, -Math.PI / 2, Math.PI / 2, -Math.PI / 2, -Math.PI / 2, 0];
  private renderer: THREE.WebGLRenderer | null = null;
  private scene = new THREE.Scene();
  private camera = new THREE.PerspectiveCamera(45, 1, 0.01, 20);
  private controls: OrbitControls | null = null;
  private links: THREE.Mesh[] = [];
  private joints: THREE.Mesh[] = [];
  private pen: THREE.Line;
  private boardGroup = new THREE.Group();
  private target: THREE.Mesh;
  private cursor: THREE.Mesh;
  private tcpMarker: THREE.Mesh;
  private trail: THREE.Points;
  private trailPts: number[] = [];
  private board: Board | null = null;
  private dirty = true;
  private raf = 0;
  private software = false;
  private lastRender = 0;
  private resizeObs: ResizeObserver | null = null;

  constructor() {
    this.el = document.createElement("div");
    this.el.className = "arm3d";
    this.el.dataset.testid = "arm3d";
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(-1.25, -0.8, 0.8); // from the operator side of the board

    const linkMat = new THREE.MeshStandardMaterial({ color: 0x9aa7b8, metalness: 0.2, roughness: 0.6 });
    const jointMat = new THREE.MeshStandardMaterial({ color: 0x2f6fd0, metalness: 0.1, roughness: 0.5 });
    const cyl = new THREE.CylinderGeometry(LINK_R, LINK_R, 1, 20);
    cyl.translate(0, 0.5, 0); // unit length along +y from the origin, scaled per segment
    for (let i = 0; i < 12; i++) {
      const m = new THREE.Mesh(cyl, linkMat);
      this.links.push(m);
      this.scene.add(m);
    }
    const jointGeo = new THREE.CylinderGeometry(0.05, 0.05, 0.12, 24);
    for (let i = 0; i < 6; i++) {
      const m = new THREE.Mesh(jointGeo, jointMat);
      this.joints.push(m);
      this.scene.add(m);
    }
    const base = new THREE.Mesh(new THREE.CylinderGeometry(0.08, 0.09, 0.02, 32), new THREE.MeshStandardMaterial({ color: 0x333840 }));
    base.rotation.x = Math.PI / 2;
    base.position.z = 0.01;
    this.scene.add(base);

    this.pen = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xffcc00 }));
    this.scene.add(this.pen);
    this.tcpMarker = new THREE.Mesh(new THREE.SphereGeometry(0.012, 16, 12), new THREE.MeshBasicMaterial({ color: 0xffcc00 }));
    this.scene.add(this.tcpMarker);

    this.target = new THREE.Mesh(new THREE.CircleGeometry(1, 32), new THREE.MeshBasicMaterial({ color: 0xe00000 }));
    this.cursor = new THREE.Mesh(new THREE.CircleGeometry(1, 32), new THREE.MeshBasicMaterial({ color: 0x1f5fff }));
    this.target.visible = false;
    this.cursor.visible = false;
    this.trail = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({ color: 0x2f6fd0, size: 5, sizeAttenuation: false }));
    this.boardGroup.add(this.target, this.cursor, this.trail);
    this.scene.add(this.boardGroup);

    this.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, -1, 2);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(2, 20, 0x556070, 0x3a4250);
    grid.rotation.x = Math.PI / 2; // the floor is the z = 0 plane
    grid.position.z = -0.03; // below the board slab (no z-fighting)
    this.scene.add(grid);
    this.scene.background = new THREE.Color(0x1c2027);

    // Ask for a context first: three.js logs an error when it cannot get one.
    const gl = webglInfo();
    // A software rasterizer (no GPU): no antialiasing, 1:1 pixels and at most 15 renders a
    // second, so the view does not starve a stimulus screen on the same machine.
    this.software = gl.software;
    if (gl.available) {
      try {
        this.renderer = new THREE.WebGLRenderer({ antialias: !gl.software, preserveDrawingBuffer: true });
      } catch {
        this.renderer = null;
      }
    }
    if (this.renderer) {
      this.renderer.setPixelRatio(gl.software ? 1 : Math.min(2, window.devicePixelRatio || 1));
      this.el.append(this.renderer.domElement);
      this.controls = new OrbitControls(this.camera, this.renderer.domElement);
      this.controls.target.set(-0.4, 0, 0.1);
      this.controls.addEventListener("change", () => (this.dirty = true));
      this.controls.update();
      this.resizeObs = new ResizeObserver(() => this.resize());
      this.resizeObs.observe(this.el);
    } else {
      this.el.append(Object.assign(document.createElement("p"), { className: "muted", textContent: "3-D view unavailable: this browser has no WebGL." }));
    }
    this.pose(this.q);
    const loop = (ts: number) => {
      this.raf = requestAnimationFrame(loop);
      if (this.dirty && this.renderer && (!this.software || ts - this.lastRender >= 66)) {
        this.dirty = false;
        this.lastRender = ts;
        this.renderer.render(this.scene, this.camera);
      }
    };
    this.raf = requestAnimationFrame(loop);
  }

  private resize(): void {
    if (!this.renderer) return;
    const w = Math.max(50, this.el.clientWidth);
    const hgt = Math.max(50, this.el.clientHeight);
    this.renderer.setSize(w, hgt, false);
    this.renderer.domElement.style.width = "100%";
    this.renderer.domElement.style.height = "100%";
    this.camera.aspect = w / hgt;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  setBoard(b: Board): void {
    this.board = b;
    const w = b.x_max_m - b.x_min_m;
    const d = b.y_max_m - b.y_min_m;
    const old = this.boardGroup.getObjectByName("board");
    if (old) this.boardGroup.remove(old);
    const slab = new THREE.Mesh(new THREE.BoxGeometry(w, d, 0.01), new THREE.MeshStandardMaterial({ color: 0xf4f4f0, roughness: 0.9 }));
    slab.name = "board";
    slab.position.set((b.x_min_m + b.x_max_m) / 2, (b.y_min_m + b.y_max_m) / 2, b.surface_z_m - 0.005);
    this.boardGroup.add(slab);
    this.dirty = true;
  }

  // Joint angles (rad) and, when known, the tool position (base frame, mm).
  pose(q: readonly number[], tcpMm?: readonly number[]): void {
    this.q = [...q];
    const F = dhFrames(q);
    const origin = (m: THREE.Matrix4) => new THREE.Vector3().setFromMatrixPosition(m);
    const zAxis = (m: THREE.Matrix4) => new THREE.Vector3().setFromMatrixColumn(m, 2);
    let li = 0;
    for (let i = 0; i < 6; i++) {
      const p0 = origin(F[i]!);
      const mid = p0.clone().addScaledVector(zAxis(F[i]!), UR5_DH[i]!.d);
      const p1 = origin(F[i + 1]!);
      this.segment(this.links[li++]!, p0, mid);
      this.segment(this.links[li++]!, mid, p1);
      const j = this.joints[i]!;
      j.position.copy(p0);
      j.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), zAxis(F[i]!));
    }
    const flange = origin(F[6]!);
    const tcp = tcpMm && tcpMm.length === 3 ? new THREE.Vector3(tcpMm[0]! / 1000, tcpMm[1]! / 1000, tcpMm[2]! / 1000) : null;
    if (tcp) {
      this.pen.geometry.setFromPoints([flange, tcp]);
      this.tcpMarker.position.copy(tcp);
      this.tcpMarker.visible = true;
    }
    this.dirty = true;
  }

  private segment(m: THREE.Mesh, a: THREE.Vector3, b: THREE.Vector3): void {
    const v = b.clone().sub(a);
    const len = v.length();
    m.visible = len > 1e-6;
    if (!m.visible) return;
    m.position.copy(a);
    m.scale.set(1, len, 1);
    m.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), v.normalize());
  }

  // Arm message arrived.
  update(q: Vec6, tcpMm: readonly number[]): void {
    this.updates++;
    this.el.dataset.updates = String(this.updates);
    this.pose(q, tcpMm);
  }

  private place(mesh: THREE.Mesh, p: Vec2 | null, radiusPx: number): void {
    if (!this.board || !p) {
      mesh.visible = false;
      return;
    }
    const [x, y] = screenToBoard(p, this.board);
    const mPerPx = (this.board.y_max_m - this.board.y_min_m) / 1060;
    mesh.position.set(x, y, this.board.surface_z_m + 0.001);
    mesh.scale.setScalar(radiusPx * mPerPx);
    mesh.visible = true;
  }

  setTarget(p: Vec2 | null, radiusPx = 25): void {
    this.place(this.target, p, radiusPx);
    this.dirty = true;
  }
  setCursor(p: Vec2 | null, radiusPx = 15): void {
    this.place(this.cursor, p, radiusPx);
    if (this.cursor.visible) this.cursor.position.z += 0.001;
    this.dirty = true;
  }
  // The board trail: one dot per step (projected cursor, mm in the base frame).
  addTrail(projectedMm: Vec2): void {
    if (!this.board) return;
    this.trailPts.push(projectedMm[0] / 1000, projectedMm[1] / 1000, this.board.surface_z_m + 0.003);
    this.trail.geometry.setAttribute("position", new THREE.Float32BufferAttribute(this.trailPts, 3));
    this.dirty = true;
  }
  clearTrail(): void {
    this.trailPts = [];
    this.trail.geometry.setAttribute("position", new THREE.Float32BufferAttribute([], 3));
    this.dirty = true;
  }

  get hasWebGL(): boolean {
    return this.renderer !== null;
  }

  dispose(): void {
    cancelAnimationFrame(this.raf);
    this.resizeObs?.disconnect();
    this.controls?.dispose();
    this.renderer?.dispose();
    this.el.remove();
  }
}
