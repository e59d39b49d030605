#!/usr/bin/python3
"""Training a calibration model written the way a researcher would with numpy/scipy/scikit-learn,
for comparison with bench/bench_calib.cpp (BM_CalibrationTrain). Same pipeline, same sizes:

  * 4 blocks x 8 trials of 7.14 s (7 s of flicker + 0.14 s latency), 9 channels, 512 Hz;
  * zero-phase Butterworth band-pass 5-60 Hz (order 4) + 50 Hz notch (Q 35), scipy sosfiltfilt;
  * 1 s windows, 0.5 s step, 13 per trial: CCA against {7, 8, 9, 12} Hz x 5 harmonics (QR of
    the centred window, product with the reference Q's, SVD per frequency) and the mean
    periodogram PSD at the true frequency; only correctly classified windows give a feature;
  * standardisation, two sklearn GaussianMixture (full, reg_covar=1e-6, n_init=5) per fold and
    K, leave-one-block-out over K in 1..4 x sigma in -0.5..0.5, the refit, d_m and v_cons.

Run with Debian's /usr/bin/python3 (one thread: OPENBLAS_NUM_THREADS=1, taskset -c 0).
Prints 'calibration_train_numpy_median: <ms> ms' (wall clock) and the CPU-time median.
"""
import argparse
import statistics
import time

import numpy as np
from scipy import signal
from sklearn.mixture import GaussianMixture

from bench_numpy import FREQS, reference_qs  # the same CCA references (7, 8, 9, 12 Hz x 5 harmonics)

FS = 512.0
WIN = 512
STEP = 256
LAT = int(round(0.14 * FS))
SIGMAS = np.round(np.arange(-5, 6) / 10.0, 1)


def protocol(rng):
    n = int(round(7.14 * FS))
    t = np.arange(n) / FS
    trials, stimuli, blocks = [], [], []
    for b in range(4):
        for s in range(8):
            amp = (1.0 if s % 2 == 0 else 0.75) * (1.0 + 0.15 * rng.standard_normal())
            ph = 2 * np.pi * rng.random()
            c = np.arange(9)[:, None]
            w = 2 * np.pi * FREQS[s // 2] * t[None, :] + ph + 0.2 * c
            x = 20.0 * c + amp * (0.5 + 0.1 * c) * (np.sin(w) + 0.4 * np.sin(2 * w)) \
                + 4.0 * rng.standard_normal((9, n)) + 2.0 * np.sin(2 * np.pi * 50.0 * t)
            trials.append(x)
            stimuli.append(s)
            blocks.append(b)
    return trials, np.array(stimuli), np.array(blocks)


def features(trials, stimuli, blocks, sos, qs, fund):
    rows, high, blk, correct, total = [], [], [], 0, 0
    for x, s, b in zip(trials, stimuli, blocks):
        xf = signal.sosfiltfilt(sos, x, axis=1)
        cls = s // 2
        k = 0
        while k * STEP + WIN <= 7 * int(FS) and LAT + k * STEP + WIN <= xf.shape[1]:
            w = xf[:, LAT + k * STEP: LAT + k * STEP + WIN]
            qx, _ = np.linalg.qr((w - w.mean(axis=1, keepdims=True)).T)
            rho = np.array([np.linalg.svd(qx.T @ q, compute_uv=False)[0] for q in qs])
            total += 1
            k += 1
            if int(np.argmax(rho)) != cls:
                continue
            correct += 1
            sc = w @ fund[cls].T
            alpha = 2.0 * np.sum(sc ** 2) / (FS * WIN) / w.shape[0]
            rows.append((rho[cls], alpha))
            high.append(s % 2 == 0)
            blk.append(b)
    return np.array(rows), np.array(high), np.array(blk), correct / total


def fit_model(x, high, k):
    mu, sd = x.mean(0), x.std(0)
    z = (x - mu) / sd
    gh = GaussianMixture(k, covariance_type="full", reg_covar=1e-6, n_init=5, random_state=0).fit(z[high])
    gl = GaussianMixture(k, covariance_type="full", reg_covar=1e-6, n_init=5, random_state=0).fit(z[~high])
    return mu, sd, gh, gl


def posterior_difference(model, x):
    mu, sd, gh, gl = model
    z = (x - mu) / sd
    return np.tanh(0.5 * (gh.score_samples(z) - gl.score_samples(z)))


def train(trials, stimuli, blocks):
    sos = np.vstack([signal.butter(4, [5.0, 60.0], btype="bandpass", fs=FS, output="sos"),
                     signal.tf2sos(*signal.iirnotch(50.0, 35.0, fs=FS))])
    qs, fund = reference_qs(WIN, FS)
    x, high, blk, cca_acc = features(trials, stimuli, blocks, sos, qs, fund)
    grid = []
    for k in (1, 2, 3, 4):
        acc = np.zeros(len(SIGMAS))
        for b in np.unique(blk):
            tr, te = blk != b, blk == b
            d = posterior_difference(fit_model(x[tr], high[tr], k), x[te])
            acc += np.array([np.mean((d > s) == high[te]) for s in SIGMAS])
        acc /= len(np.unique(blk))
        grid += [(k, s, a) for s, a in zip(SIGMAS, acc)]
    best = max(grid, key=lambda g: (round(g[2], 12), -g[0], -abs(g[1]), -g[1]))
    k, sigma = best[0], best[1]
    model = fit_model(x, high, k)
    d_m = float(np.mean(posterior_difference(model, x[high])))
    v_cons = 27.0 + 9.0 * ((d_m - sigma) / (1.0 - sigma)) ** 3
    return {"cca_accuracy": cca_acc, "K": k, "sigma": sigma, "acc": best[2], "d_m": d_m, "v_cons": v_cons}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    args = ap.parse_args()
    trials, stimuli, blocks = protocol(np.random.default_rng(2023))
    times, cpu, result = [], [], None
    for _ in range(args.runs):
        t0, c0 = time.perf_counter(), time.process_time()
        result = train(trials, stimuli, blocks)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    print(f"calibration_train_numpy_median: {1e3 * statistics.median(times):.1f} ms")
    print(f"calibration_train_numpy_cpu_median: {1e3 * statistics.median(cpu):.1f} ms")
    print(f"calibration_train_numpy_result: cca_accuracy={result['cca_accuracy']:.3f} K={result['K']} "
          f"sigma={result['sigma']} acc={result['acc']:.3f} d_m={result['d_m']:.3f} v_cons={result['v_cons']:.2f}")


if __name__ == "__main__":
    main()
