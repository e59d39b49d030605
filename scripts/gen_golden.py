#!/usr/bin/python3
"""Writes the scipy reference values ("golden files") that tests/unit/test_golden.cpp checks
the signal core against.

    /usr/bin/python3 scripts/gen_golden.py [OUT_DIR]      (default: tests/golden; `make golden`)

Needs numpy and scipy (Debian's python3-numpy / python3-scipy; written against numpy 1.24,
scipy 1.10). Every input is generated here from a fixed numpy.random.default_rng seed and
stored in the JSON next to the outputs, so the C++ test needs no Python. Floats are written
with Python's repr (shortest round-trip), i.e. at full double precision. Random inputs are
quantised to a 1e-4 grid (like ADC counts) before use, only to keep the files small: the
quantised value is the exact input scipy saw, and it round-trips through JSON unchanged.

Files:
  filters.json  Butterworth / notch designs: SOS, sosfreqz, sosfilt, sosfiltfilt,
                sosfilt_zi and the zi-initialised (steady-state) response, default padlen
  cca.json      canonical correlations (QR + SVD, cross-checked against the eigenvalue
                formula), cca_reference rows
  psd.json      one-sided periodogram at bin (scipy.signal.periodogram) and off-bin
                (direct DTFT) frequencies
  itr.json      Wolpaw ITR, cross-checked against the data set's published values
"""
import json
import math
import os
import re
import sys

try:
    import numpy as np
    import scipy
    import scipy.linalg
    import scipy.signal as sig
except ImportError as e:  # e.g. a pyenv python3 without scipy on PATH
    sys.exit(f"gen_golden.py needs numpy and scipy ({e}); run it with Debian's /usr/bin/python3 "
             "(packages python3-numpy, python3-scipy), as `make golden` does")

QUANT_INV = 1e4       # random inputs lie on a 1/QUANT_INV grid (see the module doc)
OUT_STRIDE = 8        # filter outputs are stored at every OUT_STRIDE-th sample


def quantised(a):
    # k / 10**4 is the double nearest to the decimal k·1e-4, so repr writes it in few digits.
    return np.rint(np.asarray(a, dtype=float) * QUANT_INV) / QUANT_INV


def flist(a):
    """A float array as (nested) lists of Python floats; json writes them with repr."""
    a = np.asarray(a, dtype=float)
    assert np.all(np.isfinite(a)), "non-finite value in a golden array"
    return a.tolist()


def clist(a):
    a = np.asarray(a, dtype=complex)
    return {"re": flist(a.real), "im": flist(a.imag)}


def header(what):
    return {
        "generator": "scripts/gen_golden.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "what": what,
        "relative_error": "max |ours - scipy| / max |scipy| over the whole array",
    }


# --------------------------------------------------------------------------- filters

def scipy_padlen(sos):
    """scipy's own default padlen of sosfiltfilt, read from the error it raises on a
    too-short input, then confirmed: padlen + 1 samples is the shortest accepted input."""
    try:
        sig.sosfiltfilt(sos, np.zeros(1))
        raise AssertionError("sosfiltfilt accepted a 1-sample input")
    except ValueError as e:
        m = re.search(r"which is (\d+)", str(e))
        assert m, str(e)
        padlen = int(m.group(1))
    sig.sosfiltfilt(sos, np.zeros(padlen + 1))
    try:
        sig.sosfiltfilt(sos, np.zeros(padlen))
        raise AssertionError("padlen is not the limit")
    except ValueError:
        pass
    return padlen


def design(kind, order, fs, f1, f2=None):
    if kind == "notch":
        b, a = sig.iirnotch(f1, f2, fs=fs)  # f2 = Q here
        return np.concatenate([b, a])[None, :]
    wn = f1 if kind in ("lowpass", "highpass") else [f1, f2]
    return sig.butter(order, wn, btype=kind, output="sos", fs=fs)


# name, kind, order, fs, f1, f2 (notch: f0, Q)
DESIGNS = [
    ("lp1_30_256", "lowpass", 1, 256.0, 30.0, None),
    ("lp3_40_256", "lowpass", 3, 256.0, 40.0, None),
    ("lp4_20_256", "lowpass", 4, 256.0, 20.0, None),
    ("hp1_1_256", "highpass", 1, 256.0, 1.0, None),
    ("hp5_3_256", "highpass", 5, 256.0, 3.0, None),
    ("hp10_12_256", "highpass", 10, 256.0, 12.0, None),        # project
    ("bp4_6_90_256", "bandpass", 4, 256.0, 6.0, 90.0),          # project
    ("bp4_8_88_256", "bandpass", 4, 256.0, 8.0, 88.0),          # project: FBCCA sub-band 1
    ("bp4_16_88_256", "bandpass", 4, 256.0, 16.0, 88.0),        # sub-band 2
    ("bp4_24_88_256", "bandpass", 4, 256.0, 24.0, 88.0),        # sub-band 3
    ("bp4_32_88_256", "bandpass", 4, 256.0, 32.0, 88.0),        # sub-band 4
    ("bp4_40_88_256", "bandpass", 4, 256.0, 40.0, 88.0),        # sub-band 5
    ("bp3_10_30_256", "bandpass", 3, 256.0, 10.0, 30.0),
    ("bs5_45_55_256", "bandstop", 5, 256.0, 45.0, 55.0),
    ("notch50_q35_256", "notch", 2, 256.0, 50.0, 35.0),
    ("bp4_5_60_512", "bandpass", 4, 512.0, 5.0, 60.0),          # project (online)
    ("bp1_5_60_512", "bandpass", 1, 512.0, 5.0, 60.0),
    ("bp5_7_13_512", "bandpass", 5, 512.0, 7.0, 13.0),
    ("bp5_5_60_512", "bandpass", 5, 512.0, 5.0, 60.0),          # odd, two real poles
    ("bp10_8_30_512", "bandpass", 10, 512.0, 8.0, 30.0),
    ("bp10_3_40_512", "bandpass", 10, 512.0, 3.0, 40.0),       # low edge: pairing-sensitive
    ("bp8_1_20_256", "bandpass", 8, 256.0, 1.0, 20.0),          # low edge: pairing-sensitive
    ("lp10_100_512", "lowpass", 10, 512.0, 100.0, None),
    ("hp3_2_512", "highpass", 3, 512.0, 2.0, None),
    ("bs4_48_52_512", "bandstop", 4, 512.0, 48.0, 52.0),
    ("bs3_10_100_512", "bandstop", 3, 512.0, 10.0, 100.0),     # odd, real poles, complex zeros
    ("notch50_q35_512", "notch", 2, 512.0, 50.0, 35.0),
]


def filter_inputs():
    """Per sampling rate: a 2-channel test signal (noise + in-band sinusoids + DC offsets)."""
    out = {}
    rng = np.random.default_rng(20240501)
    for fs in (256.0, 512.0):
        n = 256
        t = np.arange(n) / fs
        x = rng.normal(0.0, 1.0, (2, n))
        x[0] += 2.0 * np.sin(2 * np.pi * 10.0 * t) + 3.0
        x[1] += 1.5 * np.sin(2 * np.pi * 50.0 * t + 0.3) + 0.8 * np.cos(2 * np.pi * 31.0 * t) - 7.0
        out[fs] = quantised(x)
    return out


def gen_filters():
    inputs = filter_inputs()
    designs = []
    for name, kind, order, fs, f1, f2 in DESIGNS:
        sos = design(kind, order, fs, f1, f2)
        x = inputs[fs]
        nyq = fs / 2
        edges = [f1] if kind in ("lowpass", "highpass", "notch") else [f1, f2]
        grid = np.unique(np.concatenate([np.linspace(0.0, nyq, 25), edges, [50.0 if nyq > 50 else 10.0]]))
        _, h = sig.sosfreqz(sos, worN=grid, fs=fs)
        y = sig.sosfilt(sos, x, axis=-1)
        yff = sig.sosfiltfilt(sos, x, axis=-1)
        zi = sig.sosfilt_zi(sos)                                   # (n_sections, 2)
        # Steady-state start: the state a constant input x[:, 0] would have left.
        zi_x = zi[:, None, :] * x[None, :, 0:1]                      # (n_sections, n_channels, 2)
        yss, _ = sig.sosfilt(sos, x, axis=-1, zi=zi_x)
        c = 2.5
        yconst, _ = sig.sosfilt(sos, np.full(16, c), zi=zi * c)
        padlen = scipy_padlen(sos)
        d = {
            "name": name,
            "kind": kind,
            "order": order,
            "srate_hz": fs,
            "f1_hz": f1,
            "f2_hz": f2 if kind != "notch" else None,
            "q": f2 if kind == "notch" else None,
            "sos": flist(sos),
            "n_sections": int(sos.shape[0]),
            "n_b2_zero": int(np.sum(sos[:, 2] == 0.0)),
            "n_a2_zero": int(np.sum(sos[:, 5] == 0.0)),
            "default_padlen": padlen,
            "freqz_hz": flist(grid),
            "freqz_h": clist(h),
            "sosfilt": flist(y[:, ::OUT_STRIDE]),
            "sosfiltfilt": flist(yff[:, ::OUT_STRIDE]),
            "sosfilt_zi": flist(zi),
            "sosfilt_steady": flist(yss[:, ::OUT_STRIDE]),
            "const_input": c,
            "const_response": flist(yconst),
            "dc_gain": float(np.real(sig.sosfreqz(sos, worN=[0.0], fs=fs)[1][0])),
        }
        designs.append(d)

    # The project's online pre-processing: band-pass 5-60 Hz order 4, then the 50 Hz notch.
    fs = 512.0
    sos = np.vstack([design("bandpass", 4, fs, 5.0, 60.0), design("notch", 2, fs, 50.0, 35.0)])
    x = inputs[fs]
    zi = sig.sosfilt_zi(sos)
    yss, _ = sig.sosfilt(sos, x, axis=-1, zi=zi[:, None, :] * x[None, :, 0:1])
    grid = np.unique(np.concatenate([np.linspace(0.0, fs / 2, 25), [5.0, 50.0, 60.0]]))
    online = {
        "srate_hz": fs,
        "sos": flist(sos),
        "default_padlen": scipy_padlen(sos),
        "freqz_hz": flist(grid),
        "freqz_h": clist(sig.sosfreqz(sos, worN=grid, fs=fs)[1]),
        "sosfilt": flist(sig.sosfilt(sos, x, axis=-1)[:, ::OUT_STRIDE]),
        "sosfiltfilt": flist(sig.sosfiltfilt(sos, x, axis=-1)[:, ::OUT_STRIDE]),
        "sosfiltfilt_padlen": 10,
        "sosfiltfilt_padlen10": flist(sig.sosfiltfilt(sos, x, axis=-1, padlen=10)[:, ::OUT_STRIDE]),
        "sosfilt_steady": flist(yss[:, ::OUT_STRIDE]),
    }

    doc = header("scipy.signal.butter(output='sos', fs=), iirnotch, sosfreqz, sosfilt, sosfiltfilt, sosfilt_zi")
    doc.update({
        "output_stride": OUT_STRIDE,
        "notes": "outputs (n_channels, ceil(n/stride)) hold samples 0, stride, 2*stride, ... of "
                 "the full-length output; sosfilt_steady = sosfilt with zi = sosfilt_zi * x[:, 0]; "
                 "const_response = sosfilt(const_input * ones(16), zi = sosfilt_zi * const_input); "
                 "sosfiltfilt is padtype='odd' with the default padlen",
        "inputs": {str(int(fs)): flist(x) for fs, x in inputs.items()},
        "designs": designs,
        "online_preprocessing": online,
    })
    return doc


# --------------------------------------------------------------------------- CCA

def cca_reference(f, nh, n, fs, start=0):
    t = (start + np.arange(n)) / fs
    rows = []
    for h in range(1, nh + 1):
        rows.append(np.sin(2 * np.pi * h * f * t))
        rows.append(np.cos(2 * np.pi * h * f * t))
    return np.array(rows)


def cca_qr_svd(x, y):
    """All canonical correlations: centre, economic QR of each side, singular values."""
    qx, _ = scipy.linalg.qr((x - x.mean(axis=1, keepdims=True)).T, mode="economic")
    qy, _ = scipy.linalg.qr((y - y.mean(axis=1, keepdims=True)).T, mode="economic")
    return scipy.linalg.svdvals(qx.T @ qy)


def cca_eig(x, y):
    """Independent formula: rho_i^2 = eigenvalues of Cxx^-1 Cxy Cyy^-1 Cyx."""
    xc = x - x.mean(axis=1, keepdims=True)
    yc = y - y.mean(axis=1, keepdims=True)
    cxx, cyy, cxy = xc @ xc.T, yc @ yc.T, xc @ yc.T
    m = np.linalg.solve(cxx, cxy) @ np.linalg.solve(cyy, cxy.T)
    ev = np.sort(np.clip(np.real(np.linalg.eigvals(m)), 0.0, None))[::-1]
    return np.sqrt(ev[: min(x.shape[0], y.shape[0])])


def gen_cca():
    rng = np.random.default_rng(7)
    # name, n_channels, n_samples, srate, SSVEP frequency mixed in (None: pure noise),
    # then the (f, n_harmonics) references to score it against.
    cases = [
        ("x8x512", 8, 512, 512.0, 9.0, [(7.0, 1), (8.0, 3), (9.0, 5), (12.0, 5), (9.0, 1), (12.0, 2)]),
        ("x9x256", 9, 256, 256.0, 12.0, [(8.0, 2), (10.25, 4), (12.0, 4), (15.0, 3), (12.0, 5)]),
        ("x3x100", 3, 100, 250.0, None, [(7.0, 1), (13.0, 3), (20.0, 2)]),
    ]
    out_cases = []
    for name, p, n, fs, f_ssvep, refs in cases:
        x = rng.normal(0.0, 1.0, (p, n))
        if f_ssvep is not None:
            t = np.arange(n) / fs
            mix = rng.normal(0.0, 1.0, (p, 2))
            x += 0.4 * mix @ np.vstack([np.sin(2 * np.pi * f_ssvep * t), np.sin(2 * np.pi * 2 * f_ssvep * t + 1.0)])
        x = quantised(x)
        results = []
        for f, nh in refs:
            y = cca_reference(f, nh, n, fs)
            r = cca_qr_svd(x, y)
            r_eig = cca_eig(x, y)
            assert r.shape == r_eig.shape == (min(p, 2 * nh),), (r.shape, r_eig.shape)
            assert np.all(np.diff(r) <= 0) and r[0] <= 1.0
            assert np.max(np.abs(r - r_eig)) < 1e-10, (name, f, nh, r, r_eig)
            results.append({"f_hz": f, "n_harmonics": nh, "rho": flist(r), "rho_max": float(r[0])})
        out_cases.append({"name": name, "srate_hz": fs, "x": flist(x), "refs": results})

    ref_cases = []
    for f, nh, n, fs, start in [(8.0, 3, 16, 256.0, 0), (12.5, 2, 12, 512.0, 12345), (7.0, 5, 10, 512.0, 0),
                                (10.25, 4, 16, 256.0, 777)]:
        ref_cases.append({"f_hz": f, "n_harmonics": nh, "n_samples": n, "srate_hz": fs, "start_sample": start,
                          "y": flist(cca_reference(f, nh, n, fs, start))})

    doc = header("canonical correlations: centring, scipy.linalg.qr(mode='economic'), scipy.linalg.svdvals; "
                 "cross-checked against sqrt(eig(Cxx^-1 Cxy Cyy^-1 Cyx)); references rows sin, cos of "
                 "2 pi h f (start + n) / fs, h = 1..Nh")
    doc.update({"cases": out_cases, "references": ref_cases})
    return doc


# --------------------------------------------------------------------------- PSD

def direct_periodogram(x, f, fs):
    n = len(x)
    e = np.exp(-2j * np.pi * f * np.arange(n) / fs)
    one_sided = 1.0 if f == 0.0 or f == fs / 2 else 2.0
    return one_sided * np.abs(np.sum(x * e)) ** 2 / (fs * n)


def gen_psd():
    rng = np.random.default_rng(11)
    cases = []
    for name, n, fs in [("n256_fs256", 256, 256.0), ("n255_fs250", 255, 250.0), ("n512_fs512", 512, 512.0)]:
        t = np.arange(n) / fs
        x = rng.normal(0.0, 1.0, n) + 1.2 * np.sin(2 * np.pi * 9.0 * t + 0.4) + 0.7
        x = quantised(x)
        fbins, pxx = sig.periodogram(x, fs=fs, window="boxcar", detrend=False, scaling="density")
        # The bins are k * fs / n; k is stored so that C++ forms the frequency the same way.
        k = np.arange(len(fbins))
        assert np.allclose(fbins, k * fs / n, rtol=0, atol=1e-12)
        # Cross-check scipy against the direct formula at every bin.
        direct = np.array([direct_periodogram(x, kk * fs / n, fs) for kk in k])
        assert np.max(np.abs(direct - pxx)) <= 1e-10 * np.max(pxx)
        off = [0.37, 7.3, 8.77, 9.0 + 1e-3, 12.1, fs / 2 - 0.61, fs / 3 + 0.123]
        cases.append({
            "name": name, "srate_hz": fs, "x": flist(x),
            "bin_k": [int(v) for v in k], "bin_pxx": flist(pxx),
            "off_hz": flist(off), "off_pxx": flist([direct_periodogram(x, f, fs) for f in off]),
        })
    doc = header("scipy.signal.periodogram(x, fs, window='boxcar', detrend=False, scaling='density') at the "
                 "bins f = k fs / n; off-bin: 2 |sum x[n] exp(-j 2 pi f n / fs)|^2 / (fs n) (numpy)")
    doc.update({"cases": cases})
    return doc


# --------------------------------------------------------------------------- ITR

def wolpaw_bits(n, p):
    if p <= 1.0 / n:
        return 0.0
    b = math.log2(n) + p * math.log2(p)
    if p < 1.0:
        b += (1 - p) * math.log2((1 - p) / (n - 1))
    return b


def gen_itr():
    # Published (Kalunga et al. 2016 data set, 4 s trials, 3 classes): S1 16.32, S2 0.72 bits/min.
    assert round(wolpaw_bits(3, 44 / 48) * 60 / 4, 2) == 16.32
    assert round(wolpaw_bits(3, 22 / 48) * 60 / 4, 2) == 0.72
    cases = []
    for n, p, t in [(3, 44 / 48, 4.0), (3, 22 / 48, 4.0), (4, 0.9, 1.0), (4, 1.0, 2.5), (4, 0.25, 1.0),
                    (4, 0.1, 1.0), (2, 0.75, 3.0), (12, 0.85, 1.5), (40, 0.95, 0.8), (5, 0.2000001, 1.0),
                    (3, 0.999, 4.0)]:
        bits = wolpaw_bits(n, p)
        cases.append({"n_classes": n, "accuracy": p, "trial_s": t, "bits_per_trial": bits,
                      "bits_per_min": bits * 60.0 / t})
    doc = header("Wolpaw ITR: B = log2 N + P log2 P + (1-P) log2((1-P)/(N-1)), 0 at or below chance; "
                 "bits/min = B * 60 / T")
    doc.update({"published": [{"subject": "S1", "n_classes": 3, "accuracy": 44 / 48, "trial_s": 4.0,
                               "bits_per_min_2dp": 16.32},
                              {"subject": "S2", "n_classes": 3, "accuracy": 22 / 48, "trial_s": 4.0,
                               "bits_per_min_2dp": 0.72}],
                "cases": cases})
    return doc


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "golden")
    os.makedirs(out_dir, exist_ok=True)
    total = 0
    for name, gen in [("filters.json", gen_filters), ("cca.json", gen_cca), ("psd.json", gen_psd),
                      ("itr.json", gen_itr)]:
        path = os.path.join(out_dir, name)
        text = json.dumps(gen(), separators=(",", ":"), allow_nan=False)
        with open(path, "w") as f:
            f.write(text + "\n")
        total += len(text) + 1
        print(f"wrote {path} ({len(text) + 1} bytes)")
    print(f"total {total} bytes")


if __name__ == "__main__":
    main()
