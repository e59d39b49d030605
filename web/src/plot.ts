// Small canvas charts (no chart library): time-series lines, scatter, bars. Each redraws
// fully from its data; call draw() after changing it.
export interface Series {
  label: string;
  color: string;
  xs: number[];
  ys: number[];
  dots?: boolean;
  dash?: number[];
}

export interface PlotOptions {
  title: string;
  xLabel: string;
  yLabel: string;
  width?: number;
  height?: number;
  yMin?: number;
  yMax?: number;
  xMin?: number;
  xMax?: number;
  hLines?: { y: number; color: string; label: string }[];
  vLines?: { x: number; color: string; label: string }[];
}

function niceRange(lo: number, hi: number): [number, number] {
  if (!Number.isFinite(lo) || !Number.isFinite(hi)) return [0, 1];
  if (hi - lo < 1e-9) return [lo - 1, hi + 1];
  const pad = (hi - lo) * 0.05;
  return [lo - pad, hi + pad];
}

function ticks(lo: number, hi: number, n = 5): number[] {
  const span = hi - lo;
  const step0 = span / n;
  const mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) ?? mag * 10;
  const out: number[] = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

export class Plot {
  readonly canvas: HTMLCanvasElement;
  series: Series[] = [];
  constructor(public opts: PlotOptions) {
    this.canvas = document.createElement("canvas");
    this.canvas.className = "plot";
    const w = opts.width ?? 460;
    const h = opts.height ?? 220;
    const dpr = window.devicePixelRatio || 1;
    this.canvas.width = w * dpr;
    this.canvas.height = h * dpr;
    this.canvas.style.width = `${w}px`;
    this.canvas.style.height = `${h}px`;
    this.draw();
  }

  draw(): void {
    const c = this.canvas.getContext("2d");
    if (!c) return;
    const dpr = window.devicePixelRatio || 1;
    const W = this.canvas.width / dpr;
    const H = this.canvas.height / dpr;
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.fillStyle = "#fff";
    c.fillRect(0, 0, W, H);
    const L = 52, R = 10, T = 24, B = 36;
    const xs = this.series.flatMap((s) => s.xs);
    const ys = this.series.flatMap((s) => s.ys).concat((this.opts.hLines ?? []).map((l) => l.y));
    let [x0, x1] = niceRange(Math.min(...xs), Math.max(...xs));
    let [y0, y1] = niceRange(Math.min(...ys), Math.max(...ys));
    if (this.opts.xMin !== undefined) x0 = this.opts.xMin;
    if (this.opts.xMax !== undefined) x1 = this.opts.xMax;
    if (this.opts.yMin !== undefined) y0 = this.opts.yMin;
    if (this.opts.yMax !== undefined) y1 = this.opts.yMax;
    if (xs.length === 0) [x0, x1] = [this.opts.xMin ?? 0, this.opts.xMax ?? 1];
    const px = (x: number) => L + ((x - x0) / (x1 - x0 || 1)) * (W - L - R);
    const py = (y: number) => H - B - ((y - y0) / (y1 - y0 || 1)) * (H - T - B);

    c.font = "11px sans-serif";
    c.strokeStyle = "#e3e6ea";
    c.fillStyle = "#555";
    c.lineWidth = 1;
    c.textAlign = "right";
    for (const v of ticks(y0, y1)) {
      c.beginPath();
      c.moveTo(L, py(v));
      c.lineTo(W - R, py(v));
      c.stroke();
      c.fillText(String(+v.toPrecision(4)), L - 4, py(v) + 4);
    }
    c.textAlign = "center";
    for (const v of ticks(x0, x1)) {
      c.beginPath();
      c.moveTo(px(v), T);
      c.lineTo(px(v), H - B);
      c.stroke();
      c.fillText(String(+v.toPrecision(4)), px(v), H - B + 14);
    }
    c.strokeStyle = "#888";
    c.strokeRect(L, T, W - L - R, H - T - B);
    c.fillStyle = "#222";
    c.font = "bold 12px sans-serif";
    c.textAlign = "left";
    c.fillText(this.opts.title, L, 15);
    c.font = "11px sans-serif";
    c.textAlign = "center";
    c.fillText(this.opts.xLabel, (L + W - R) / 2, H - 6);
    c.save();
    c.translate(12, (T + H - B) / 2);
    c.rotate(-Math.PI / 2);
    c.fillText(this.opts.yLabel, 0, 0);
    c.restore();

    c.save();
    c.beginPath();
    c.rect(L, T, W - L - R, H - T - B);
    c.clip();
    for (const l of this.opts.hLines ?? []) {
      c.strokeStyle = l.color;
      c.setLineDash([4, 3]);
      c.beginPath();
      c.moveTo(L, py(l.y));
      c.lineTo(W - R, py(l.y));
      c.stroke();
      c.setLineDash([]);
    }
    for (const l of this.opts.vLines ?? []) {
      c.strokeStyle = l.color;
      c.setLineDash([4, 3]);
      c.beginPath();
      c.moveTo(px(l.x), T);
      c.lineTo(px(l.x), H - B);
      c.stroke();
      c.setLineDash([]);
    }
    for (const s of this.series) {
      c.strokeStyle = s.color;
      c.fillStyle = s.color;
      c.lineWidth = 1.6;
      if (s.dots) {
        for (let i = 0; i < s.xs.length; i++) {
          c.beginPath();
          c.arc(px(s.xs[i]!), py(s.ys[i]!), 2.2, 0, 2 * Math.PI);
          c.fill();
        }
      } else {
        c.setLineDash(s.dash ?? []);
        c.beginPath();
        s.xs.forEach((x, i) => (i ? c.lineTo(px(x), py(s.ys[i]!)) : c.moveTo(px(x), py(s.ys[i]!))));
        c.stroke();
        c.setLineDash([]);
      }
    }
    c.restore();
    // Legend, top right.
    c.textAlign = "right";
    let lx = W - R - 4;
    for (const s of [...this.series].reverse()) {
      const tw = c.measureText(s.label).width;
      c.fillStyle = "#333";
      c.fillText(s.label, lx, 15);
      c.fillStyle = s.color;
      c.fillRect(lx - tw - 14, 8, 10, 8);
      lx -= tw + 26;
    }
  }
}

// Grouped bars: one group per category, one bar per series value (null = none).
export function barChart(title: string, yLabel: string, cats: string[], groups: { label: string; color: string; values: (number | null)[] }[], w = 420, h = 220): HTMLCanvasElement {
  const canvas = document.createElement("canvas");
  canvas.className = "plot";
  const dpr = window.devicePixelRatio || 1;
  canvas.width = w * dpr;
  canvas.height = h * dpr;
  canvas.style.width = `${w}px`;
  canvas.style.height = `${h}px`;
  const c = canvas.getContext("2d");
  if (!c) return canvas;
  c.setTransform(dpr, 0, 0, dpr, 0, 0);
  c.fillStyle = "#fff";
  c.fillRect(0, 0, w, h);
  const L = 52, R = 10, T = 24, B = 36;
  const vals = groups.flatMap((g) => g.values.filter((v): v is number => v !== null));
  const y1 = Math.max(...vals, 0) > 0 ? Math.max(...vals) * 1.15 : 1; // all zero or none: a 0..1 axis
  const py = (y: number) => h - B - (y / y1) * (h - T - B);
  c.font = "11px sans-serif";
  c.fillStyle = "#555";
  c.strokeStyle = "#e3e6ea";
  c.textAlign = "right";
  for (const v of ticks(0, y1)) {
    c.beginPath();
    c.moveTo(L, py(v));
    c.lineTo(w - R, py(v));
    c.stroke();
    c.fillText(String(+v.toPrecision(4)), L - 4, py(v) + 4);
  }
  const gw = (w - L - R) / cats.length;
  const bw = (gw * 0.7) / groups.length;
  cats.forEach((cat, ci) => {
    c.fillStyle = "#333";
    c.textAlign = "center";
    c.fillText(cat, L + gw * (ci + 0.5), h - B + 14);
    groups.forEach((g, gi) => {
      const v = g.values[ci];
      if (v === null || v === undefined) return;
      const x = L + gw * ci + gw * 0.15 + bw * gi;
      c.fillStyle = g.color;
      c.fillRect(x, py(v), bw - 2, h - B - py(v));
      c.fillStyle = "#222";
      c.fillText(String(+v.toPrecision(3)), x + bw / 2, py(v) - 3);
    });
  });
  c.strokeStyle = "#888";
  c.strokeRect(L, T, w - L - R, h - T - B);
  c.fillStyle = "#222";
  c.font = "bold 12px sans-serif";
  c.textAlign = "left";
  c.fillText(title, L, 15);
  c.font = "11px sans-serif";
  c.save();
  c.translate(12, (T + h - B) / 2);
  c.rotate(-Math.PI / 2);
  c.textAlign = "center";
  c.fillText(yLabel, 0, 0);
  c.restore();
  c.textAlign = "right";
  let lx = w - R - 4;
  for (const g of [...groups].reverse()) {
    const tw = c.measureText(g.label).width;
    c.fillStyle = "#333";
    c.fillText(g.label, lx, 15);
    c.fillStyle = g.color;
    c.fillRect(lx - tw - 14, 8, 10, 8);
    lx -= tw + 26;
  }
  return canvas;
}
