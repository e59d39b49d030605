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


def reference_bases(window, fs):
    """Per frequency: Q (window, 2*N_HARMONICS) of the centred sin/cos references, stacked
    column-wise, and the fundamental's sin and cos rows for the PSD."""
    t = np.arange(window) / fs
    qs, fundamentals = [], []
    for f in FREQS:
        y = np.vstack([fn(2 * np.pi * h * f * t) for h in range(1, N_HARMONICS + 1) for fn in (np.sin, np.cos)])
        q, _ = np.linalg.qr((y - y.mean(axis=1, keepdims=True)).T)
        qs.append(q)
        fundamentals.append(y[:2])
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

    for name, value in results.items():
        print(f"{name}: {value:.1f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
