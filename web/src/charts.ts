// Charts on uPlot (bundled by Vite with its CSS; no CDN at run time): the live speed and
// velocity plots, the Fig. 5a feature scatter, the eq. 9 speed curve and the Fig. 10/11 bars.
// Each chart takes its container's width (a ResizeObserver calls setSize) and uPlot draws its
// canvas at devicePixelRatio, following changes of it (zoom, another screen) by itself.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";

export interface RefLine {
  at: number;
  color: string;
  label: string;
}

export interface Frame {
  title: string;
  xLabel: string;
  yLabel: string;
  width?: number; // css px until the container is measured
  height?: number; // plotting area + axes, css px (title and legend come on top of it)
  x?: [number, number]; // fixed ranges (default: the data's)
  y?: [number, number];
  logY?: boolean;
  hLines?: RefLine[]; // dashed reference lines across the plot
  vLines?: RefLine[];
}

export interface LineSpec {
  label: string;
  color: string;
  dash?: number[];
}

export interface PointSet {
  label: string;
  color: string;
  points: readonly (readonly [number, number])[];
}

export interface BarGroup {
  label: string;
  color: string;
  values: (number | null)[];
}

const AXIS: uPlot.Axis = {
  font: "11px sans-serif",
  labelFont: "11px sans-serif",
  stroke: "#555",
  grid: { stroke: "#e3e6ea", width: 1 },
  ticks: { stroke: "#c9ced6", width: 1, size: 4 },
};

// One uPlot instance in a div of its own that fills the container's width. Removing the div
// from the page destroys the chart (uPlot keeps window listeners until then); destroy() does it
// at once.
export class Chart {
  readonly el: HTMLDivElement;
  readonly plot: uPlot;
  private readonly resize: ResizeObserver;
  private shown = false;
  private gone = false;

  constructor(opts: uPlot.Options, data: uPlot.AlignedData) {
    this.el = document.createElement("div");
    this.el.className = "chart";
    this.plot = new uPlot(opts, data, this.el);
    this.resize = new ResizeObserver((entries) => this.fit(entries[0]?.contentRect.width ?? 0));
    this.resize.observe(this.el);
  }

  setData(data: uPlot.AlignedData): void {
    if (!this.gone) this.plot.setData(data);
  }

  destroy(): void {
    if (this.gone) return;
    this.gone = true;
    this.resize.disconnect();
    this.plot.destroy();
  }

  private fit(contentWidth: number): void {
    if (!this.el.isConnected) {
      if (this.shown) this.destroy();
      return;
    }
    this.shown = true;
    const width = Math.floor(contentWidth);
    if (width > 0 && width !== this.plot.width) this.plot.setSize({ width, height: this.plot.height });
  }
}

// Time series (or any y over x): data [xs, ys of each series]; setData() with new arrays.
export function lineChart(f: Frame, series: LineSpec[]): Chart {
  return new Chart(
    options(f, [
      { label: f.xLabel, value: (_u, v) => fmtVal(v) },
      ...series.map((s): uPlot.Series => ({ label: s.label, stroke: s.color, width: 1.6, dash: s.dash, value: (_u, v) => fmtVal(v), points: { show: false } })),
    ]),
    [[], ...series.map(() => [])],
  );
}

// Points only (no lines): one (x, y) cloud per set. uPlot's aligned data: one x array (every
// set's x, sorted) and per set its y where the point is its own, null elsewhere.
export function scatterChart(f: Frame, sets: PointSet[]): Chart {
  const all = sets.flatMap((s, k) => s.points.map((p) => ({ k, x: p[0], y: p[1] }))).sort((a, b) => a.x - b.x);
  const ys = sets.map((_, k) => all.map((p) => (p.k === k ? p.y : null)));
  const opts = options(f, [
    { label: f.xLabel },
    ...sets.map((s): uPlot.Series => ({ label: s.label, stroke: s.color, fill: s.color, paths: () => null, points: { show: true, size: 5, width: 1, stroke: s.color, fill: s.color } })),
  ]);
  opts.legend = { live: false };
  opts.cursor = { show: false };
  return new Chart(opts, [all.map((p) => p.x), ...ys]);
}

// Grouped bars, one group per category, each value labelled (null: no bar). One or two
// series: one bar on the category, or the first left of it and the second right of it.
export function barChart(title: string, yLabel: string, cats: string[], groups: BarGroup[], catLabel = ""): Chart {
  const top = Math.max(0, ...groups.flatMap((g) => g.values.filter((v): v is number => v !== null)));
  const f: Frame = { title, xLabel: "", yLabel, x: [-0.5, cats.length - 0.5], y: [0, top > 0 ? top * 1.15 : 1] };
  const bars = (i: number) => uPlot.paths.bars?.({ size: [0.35, 80], align: groups.length === 1 ? 0 : i === 0 ? -1 : 1 });
  const opts = options(f, [
    { label: catLabel, value: (_u, v) => cats[v] ?? "" },
    ...groups.map((g, i): uPlot.Series => ({ label: g.label, stroke: g.color, fill: g.color, width: 0, paths: bars(i), points: { show: false }, value: (_u, v) => fmtVal(v) })),
  ]);
  opts.axes = [{ ...AXIS, size: 26, grid: { show: false }, splits: () => cats.map((_, i) => i), values: (_u, splits) => splits.map((i) => cats[i] ?? "") }, opts.axes![1]!];
  opts.plugins!.push({ hooks: { draw: (u) => labelBars(u, groups.length) } });
  return new Chart(opts, [cats.map((_, i) => i), ...groups.map((g) => g.values)]);
}

function options(f: Frame, series: uPlot.Series[]): uPlot.Options {
  return {
    title: f.title,
    width: f.width ?? 440,
    height: f.height ?? 220,
    series,
    scales: {
      x: { time: false, range: f.x ?? autoRange(false) },
      y: f.logY ? { distr: 3, range: f.y ?? autoRange(true) } : { range: f.y ?? autoRange(false) },
    },
    axes: [
      { ...AXIS, label: f.xLabel, labelSize: f.xLabel ? 16 : 0, size: 26 },
      { ...AXIS, label: f.yLabel, labelSize: 18, size: 46, ...(f.logY ? { grid: { ...AXIS.grid, filter: decades }, ticks: { ...AXIS.ticks, filter: decades } } : {}) },
    ],
    cursor: { drag: { x: false, y: false, setScale: false } },
    plugins: [refLines(f.hLines ?? [], f.vLines ?? [])],
  };
}

// The data's range with a margin; something sensible before there is data.
function autoRange(log: boolean): uPlot.Range.Function {
  return (_u, lo, hi) => {
    if (lo === null || hi === null || !Number.isFinite(lo) || !Number.isFinite(hi)) return log ? [1, 10] : [0, 1];
    if (log) return uPlot.rangeLog(lo, hi, 10, false);
    return hi - lo < 1e-9 ? [lo - 1, hi + 1] : uPlot.rangeNum(lo, hi, 0.05, true);
  };
}

// A log axis: grid lines and ticks at the powers of ten only.
const decades: uPlot.Axis.Filter = (_u, splits) => splits.map((v) => (Math.abs(Math.log10(v) - Math.round(Math.log10(v))) < 1e-9 ? v : null));

function fmtVal(v: number | null): string {
  return v === null || !Number.isFinite(v) ? "–" : String(+v.toPrecision(4));
}

// Dashed horizontal and vertical reference lines with their labels, drawn over the series.
function refLines(hs: RefLine[], vs: RefLine[]): uPlot.Plugin {
  return {
    hooks: {
      draw: (u) => {
        if (!hs.length && !vs.length) return;
        const { ctx, bbox } = u;
        const px = uPlot.pxRatio;
        ctx.save();
        ctx.beginPath();
        ctx.rect(bbox.left, bbox.top, bbox.width, bbox.height);
        ctx.clip();
        ctx.lineWidth = px;
        ctx.font = `${Math.round(10 * px)}px sans-serif`;
        for (const l of hs) {
          const y = u.valToPos(l.at, "y", true);
          dashed(ctx, l.color, px, bbox.left, y, bbox.left + bbox.width, y);
          ctx.textAlign = "left";
          ctx.fillText(l.label, bbox.left + 4 * px, y - 3 * px);
        }
        for (const l of vs) {
          const x = u.valToPos(l.at, "x", true);
          dashed(ctx, l.color, px, x, bbox.top, x, bbox.top + bbox.height);
          ctx.textAlign = "left";
          ctx.fillText(l.label, x + 3 * px, bbox.top + 11 * px);
        }
        ctx.restore();
      },
    },
  };
}

function dashed(ctx: CanvasRenderingContext2D, color: string, px: number, x0: number, y0: number, x1: number, y1: number): void {
  ctx.strokeStyle = color;
  ctx.fillStyle = color;
  ctx.setLineDash([4 * px, 3 * px]);
  ctx.beginPath();
  ctx.moveTo(x0, y0);
  ctx.lineTo(x1, y1);
  ctx.stroke();
  ctx.setLineDash([]);
}

// Each bar's value above it (the bars sit where barChart's align puts them).
function labelBars(u: uPlot, n: number): void {
  const { ctx } = u;
  const px = uPlot.pxRatio;
  const xs = u.data[0];
  const col = xs.length > 1 ? Math.abs(u.valToPos(1, "x", true) - u.valToPos(0, "x", true)) : u.bbox.width;
  ctx.save();
  ctx.font = `${Math.round(11 * px)}px sans-serif`;
  ctx.fillStyle = "#222";
  ctx.textAlign = "center";
  for (let si = 1; si < u.series.length; si++) {
    const ys = u.data[si] ?? [];
    const bar = Math.min(col * 0.35, 80 * px);
    const shift = n === 1 ? 0 : si === 1 ? -bar / 2 : bar / 2;
    for (let i = 0; i < xs.length; i++) {
      const v = ys[i];
      if (v === null || v === undefined) continue;
      ctx.fillText(String(+v.toPrecision(3)), u.valToPos(xs[i]!, "x", true) + shift, u.valToPos(v, "y", true) - 3 * px);
    }
  }
  ctx.restore();
}
