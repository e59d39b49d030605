// Sampled sinusoidal stimulation (method.md §1): the luminance of displayed frame n is
// L_n = L_max * (1 + sin(2*pi*f*n/R + phi)) / 2 with R the measured refresh rate. Frames are
// counted from requestAnimationFrame timestamps, so a dropped frame still advances n and the
// phase stays locked to the display.

export function luminance(lmax: number, freqHz: number, n: number, refreshHz: number, phase = 0): number {
  return (lmax * (1 + Math.sin((2 * Math.PI * freqHz * n) / refreshHz + phase))) / 2;
}

// Refresh-rate estimate from frame intervals: the median of the last `size` intervals
// (robust to the odd long frame), in Hz.
export class RefreshMeter {
  private readonly buf: number[] = [];
  constructor(private readonly size = 120) {}
  push(intervalMs: number): void {
    if (!(intervalMs > 0) || intervalMs > 1000) return;
    this.buf.push(intervalMs);
    if (this.buf.length > this.size) this.buf.shift();
  }
  get count(): number {
    return this.buf.length;
  }
  hz(): number {
    if (this.buf.length === 0) return 0;
    const s = [...this.buf].sort((a, b) => a - b);
    const mid = s[Math.floor(s.length / 2)] ?? 0;
    return mid > 0 ? 1000 / mid : 0;
  }
}

// Interval statistics between two frame reports (the `frames` message), ms.
export class IntervalStats {
  private xs: number[] = [];
  push(ms: number): void {
    this.xs.push(ms);
  }
  get size(): number {
    return this.xs.length;
  }
  take(): { mean: number; sd: number; p99: number; max: number } {
    const xs = this.xs;
    this.xs = [];
    if (xs.length === 0) return { mean: 0, sd: 0, p99: 0, max: 0 };
    const mean = xs.reduce((a, b) => a + b, 0) / xs.length;
    const sd = Math.sqrt(xs.reduce((a, b) => a + (b - mean) ** 2, 0) / xs.length);
    const s = [...xs].sort((a, b) => a - b);
    const p99 = s[Math.min(s.length - 1, Math.ceil(0.99 * s.length) - 1)] ?? 0;
    return { mean, sd, p99, max: s[s.length - 1] ?? 0 };
  }
}

// What the display can hold: below 2 x f_max the top frequency cannot be shown at all
// (Nyquist); below 4 frames per period the flicker is strongly distorted (e.g. 12 Hz on a
// 30 Hz display: 2.5 frames per period).
export function refreshWarning(refreshHz: number, maxFreqHz: number): string | null {
  if (refreshHz <= 0) return null;
  if (refreshHz < 2 * maxFreqHz)
    return `Display refresh ${refreshHz.toFixed(1)} Hz is below twice the highest stimulus frequency (${maxFreqHz} Hz): the stimuli cannot be shown. Use a display of at least 60 Hz.`;
  if (refreshHz < 4 * maxFreqHz)
    return `Display refresh ${refreshHz.toFixed(1)} Hz gives fewer than 4 frames per period at ${maxFreqHz} Hz: the flicker is distorted. Use a display of at least 60 Hz.`;
  return null;
}
