#!/usr/bin/env python3
"""The online decision step of SSVEP Reach written the way a researcher would with numpy/scipy,
for comparison with bench/bench_core.cpp (BM_DecisionStep). Same arithmetic, same sizes:

  * 9 channels at 512 Hz, 1 s window, 256 new samples (0.5 s) per step;
  * causal Butterworth band-pass 5-60 Hz (order 4) + 50 Hz notch (Q 35) as SOS,
    scipy.signal.sosfilt with the zi state carried between chunks;
  * a ring buffer of the latest window, put in time order for scoring;
  * CCA against {7, 8, 9, 12} Hz x 5 harmonics: numpy.linalg.qr of the centred window,
    product with the precomputed reference Q's, numpy.linalg.svd per frequency;
  * the mean PSD (one-sided periodogram) at the winning frequency.

A second version does what the C++ decoder does since it became incremental, at numpy's best
(one block per step, batched linear algebra): the sums X·Y_absᵀ, X·Xᵀ, Σx of each new 0.5 s
block with references in absolute time, the window's sums by adding the last two blocks, a
rotation to the window's own time frame, the Cholesky of the covariance and the largest singular
value per frequency. The figure the C++ is compared with is the faster of the two.

Run with Debian's /usr/bin/python3 (numpy 1.24, scipy 1.10). Prints 'name: value unit' lines.
"""
import argparse
import statistics
import sys
import time

import numpy as np
from scipy import signal

FS = 512.0
N_CHANNELS = 9
WINDOW = 512
CHUNK = 256
FREQS = (7.0, 8.0, 9.0, 12.0)
N_HARMONICS = 5
STREAM_CHUNKS = 240


def synthetic_stream(rng, n_channels, n, fs):
    """Raw EEG-like stream (n_channels, n): DC offset, drift, SSVEP with harmonics, hum, noise."""
    t = np.arange(n) / fs
    f = np.asarray(FREQS)[(np.arange(n) // int(4 * fs)) % len(FREQS)]
    x = np.empty((n_channels, n))
    for c in range(n_channels):
        offset = 200.0 * (rng.random() - 0.5)
        gain = 0.5 + rng.random()
        phase = 2 * np.pi * rng.random()
        s = sum(gain / h * np.sin(2 * np.pi * h * f * t + h * phase) for h in range(1, 4))
        drift = signal.lfilter([0.05], [1.0, -0.999], rng.standard_normal(n))
        x[c] = offset + drift + s + 0.3 * np.sin(2 * np.pi * 50.0 * t) + 2.0 * rng.standard_normal(n)
    return x


def reference_qs(window, fs):
    """Per frequency: Q (window, 2*N_HARMONICS) of the centred sin/cos references, and the
    fundamental's sin and cos rows for the PSD (two lists; bench_calib_numpy.py uses them too)."""
    t = np.arange(window) / fs
    qs, fundamentals = [], []
    for f in FREQS:
        y = np.vstack([fn(2 * np.pi * h * f * t) for h in range(1, N_HARMONICS + 1) for fn in (np.sin, np.cos)])
        q, _ = np.linalg.qr((y - y.mean(axis=1, keepdims=True)).T)
        qs.append(q)
        fundamentals.append(y[:2])
    return qs, fundamentals


def reference_bases(window, fs):
    """reference_qs with the Q's stacked column-wise, for one product with all of them."""
    qs, fundamentals = reference_qs(window, fs)
    return np.hstack(qs), fundamentals


class OnlineDecoder:
    def __init__(self, fs=FS, n_channels=N_CHANNELS, window=WINDOW):
        sos = signal.butter(4, [5.0, 60.0], btype="bandpass", fs=fs, output="sos")
        b, a = signal.iirnotch(50.0, 35.0, fs=fs)
        self.sos = np.vstack([sos, signal.tf2sos(b, a)])
        self.zi = None
        self.fs = fs
        self.window = window
        self.ring = np.zeros((n_channels, window))
        self.head = 0
        self.seen = 0
        self.q_all, self.fundamentals = reference_bases(window, fs)
        self.width = 2 * N_HARMONICS

    def push(self, chunk):
        if self.zi is None:  # prime with the first sample: no start-up step from a DC offset
            self.zi = signal.sosfilt_zi(self.sos)[:, None, :] * chunk[None, :, :1]
        y, self.zi = signal.sosfilt(self.sos, chunk, axis=1, zi=self.zi)
        n = y.shape[1]
        idx = (self.head + np.arange(n)) % self.window
        self.ring[:, idx] = y
        self.head = (self.head + n) % self.window
        self.seen += n

    def decide(self):
        x = np.concatenate([self.ring[:, self.head:], self.ring[:, :self.head]], axis=1)
        xc = x - x.mean(axis=1, keepdims=True)
        qx, _ = np.linalg.qr(xc.T)
        m = qx.T @ self.q_all
        rho = np.array([min(1.0, np.linalg.svd(m[:, i * self.width:(i + 1) * self.width], compute_uv=False)[0])
                        for i in range(len(FREQS))])
        best = int(np.argmax(rho))
        s, c = self.fundamentals[best]
        alpha = 2.0 * np.mean((x @ s) ** 2 + (x @ c) ** 2) / (self.fs * self.window)
        return best, rho, alpha


class IncrementalDecoder(OnlineDecoder):
    """The block-sums decision step (bench/bench_core.cpp's arithmetic) in numpy."""

    def __init__(self, fs=FS, n_channels=N_CHANNELS, window=WINDOW, block=CHUNK):
        super().__init__(fs, n_channels, window)
        self.block = block
        self.n_blocks = window // block
        # y(τ) of one block, (2H·F, block), rows sin, cos per (frequency, harmonic).
        tau = np.arange(block) / fs
        self.omega = np.array([2 * np.pi * h * f / fs for f in FREQS for h in range(1, N_HARMONICS + 1)])
        ph = np.outer(self.omega, np.arange(block))
        self.y_block = np.empty((2 * len(self.omega), block))
        self.y_block[0::2], self.y_block[1::2] = np.sin(ph), np.cos(ph)
        del tau
        t = np.arange(window) / fs
        ys, whiten = [], []
        for f in FREQS:
            y = np.vstack([fn(2 * np.pi * h * f * t) for h in range(1, N_HARMONICS + 1) for fn in (np.sin, np.cos)])
            _, r = np.linalg.qr((y - y.mean(axis=1, keepdims=True)).T)
            ys.append(y.sum(axis=1))
            whiten.append(np.linalg.inv(r))
        self.y_sums = np.concatenate(ys)            # Σ_τ y(τ) over one window
        self.whiten = np.stack(whiten)              # (F, 2H, 2H): R⁻¹ of each centred reference
        self.blocks = []                            # (xy_abs, xx, xsum) of the latest blocks

    def rotation(self, t0):
        th = self.omega * t0
        return np.cos(th), np.sin(th)

    def push(self, chunk):
        start = self.seen
        super().push(chunk)
        x = self.ring[:, (start + np.arange(chunk.shape[1])) % self.window]  # the filtered chunk
        p = x @ self.y_block.T                       # block frame, (C, 2K)
        c, s = self.rotation(start)
        xy = np.empty_like(p)
        xy[:, 0::2] = c * p[:, 0::2] + s * p[:, 1::2]
        xy[:, 1::2] = c * p[:, 1::2] - s * p[:, 0::2]
        self.blocks = (self.blocks + [(xy, x @ x.T, x.sum(axis=1))])[-self.n_blocks:]

    def decide(self):
        xy = sum(b[0] for b in self.blocks)
        xx = sum(b[1] for b in self.blocks)
        xs = sum(b[2] for b in self.blocks)
        c, s = self.rotation(self.seen - self.window)
        b = np.empty_like(xy)
        b[:, 0::2] = c * xy[:, 0::2] - s * xy[:, 1::2]
        b[:, 1::2] = s * xy[:, 0::2] + c * xy[:, 1::2]
        b -= np.outer(xs / self.window, self.y_sums)
        l = np.linalg.cholesky(xx - np.outer(xs, xs) / self.window)
        m = np.linalg.solve(l, b)                     # L⁻¹ X_c Y_cᵀ, (C, 2K)
        m = m.reshape(m.shape[0], len(FREQS), self.width).transpose(1, 0, 2) @ self.whiten
        rho = np.minimum(1.0, np.linalg.svd(m, compute_uv=False)[:, 0])
        best = int(np.argmax(rho))
        j = best * self.width
        alpha = 2.0 * np.mean(xy[:, j] ** 2 + xy[:, j + 1] ** 2) / (self.fs * self.window)
        return best, rho, alpha


def median_us(fn, iterations, warmup):
    for _ in range(warmup):
        fn()
    samples = []
    clock = time.perf_counter_ns
    for _ in range(iterations):
        t0 = clock()
        fn()
        samples.append(clock() - t0)
    return statistics.median(samples) / 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=3000)
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--seed", type=int, default=20160101)
    args = ap.parse_args()

    rng = np.random.default_rng(args.seed)
    stream = synthetic_stream(rng, N_CHANNELS, CHUNK * STREAM_CHUNKS, FS)
    chunks = [np.ascontiguousarray(stream[:, i * CHUNK:(i + 1) * CHUNK]) for i in range(STREAM_CHUNKS)]

    dec = OnlineDecoder()
    state = {"next": 0}

    def next_chunk():
        c = chunks[state["next"]]
        state["next"] = (state["next"] + 1) % len(chunks)
        return c

    while dec.seen < dec.window:
        dec.push(next_chunk())

    def step():
        dec.push(next_chunk())
        return dec.decide()

    results = {"decision_step_numpy_median": median_us(step, args.iterations, args.warmup)}

    # Components, on the same decoder (its state keeps advancing).
    results["causal_filter_256_numpy_median"] = median_us(
        lambda: signal.sosfilt(dec.sos, next_chunk(), axis=1, zi=dec.zi), args.iterations, args.warmup)
    window = np.concatenate([dec.ring[:, dec.head:], dec.ring[:, :dec.head]], axis=1)

    def cca_only():
        xc = window - window.mean(axis=1, keepdims=True)
        qx, _ = np.linalg.qr(xc.T)
        m = qx.T @ dec.q_all
        return [np.linalg.svd(m[:, i * dec.width:(i + 1) * dec.width], compute_uv=False)[0] for i in range(len(FREQS))]

    results["cca_correlations_numpy_median"] = median_us(cca_only, args.iterations, args.warmup)

    # The incremental version: checked against the QR version on the same stream, then timed.
    inc, ref = IncrementalDecoder(), OnlineDecoder()
    for i in range(8):
        inc.push(chunks[i])
        ref.push(chunks[i])
        if ref.seen >= ref.window:
            (b1, r1, a1), (b2, r2, a2) = inc.decide(), ref.decide()
            if b1 != b2 or np.max(np.abs(r1 - r2)) > 1e-10 or abs(a1 - a2) > 1e-10 * abs(a2):
                print(f"bench_numpy: incremental decoder disagrees with the QR one: {r1} vs {r2}", file=sys.stderr)
                return 1
    state["next"] = 8

    def step_sums():
        inc.push(next_chunk())
        return inc.decide()

    results["decision_step_numpy_sums_median"] = median_us(step_sums, args.iterations, args.warmup)

    for name, value in results.items():
        print(f"{name}: {value:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
