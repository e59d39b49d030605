"""`reach export --recording` writes GDF, EDF+ and BDF+ that MNE 1.3 (Debian's python3-mne) reads
as written: the rate, the channel names, the samples in volts (µV x 1e-6) within the format's
resolution, and every marker as an annotation at its sample (GDF: the code as description;
EDF+/BDF+: the label, else the code). Two kept recordings are made here (PATH.json + PATH.f32,
calib::save_recording's layout): one whose length divides into short records, one at 250 Hz of
a prime length (EDF/BDF pad the last 1 s record). Usage errors have the program's form.

usage: export_mne.py REACH"""
import json
import os
import subprocess
import sys
import tempfile
import warnings

import numpy as np

warnings.simplefilter("ignore")
import mne  # noqa: E402

mne.set_log_level("ERROR")

FAILURES = []


def check(cond, what):
    if not cond:
        FAILURES.append(what)
        print("FAIL:", what)


def kept_recording(path, srate, n, names, events, seed):
    """A kept recording as calib::save_recording writes it; returns the (channels, n) float32 data."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / srate
    x = np.stack([20 * np.sin(2 * np.pi * (7 + k) * t) + rng.normal(0, 5, n) for k in range(len(names))]).astype(np.float32)
    x[1, 10] = 0.0
    x.T.astype("<f4").tofile(path + ".f32")  # sample-major, interleaved
    meta = {"format_version": 1, "samples_file": os.path.basename(path) + ".f32", "srate_hz": srate,
            "channel_names": names, "n_samples": n,
            "events": [{"sample": s, "code": c, "duration_samples": d, "label": lab} for s, c, d, lab in events],
            "protocol": {"n_blocks": 4, "n_stimuli": 8, "cue_s": 2.0, "flicker_s": 7.0, "rest_s": 5.0,
                         "lead_in_s": 1.0, "latency_s": 0.14, "seed": 1},
            "trials": []}
    with open(path + ".json", "w") as f:
        json.dump(meta, f)
    return x


def edf_scales(path):
    """Physical and digital ranges of each signal, parsed from the EDF/BDF header text."""
    with open(path, "rb") as f:
        h = f.read(256)
        ns = int(h[252:256])
        s = f.read(256 * ns)
    o = (16 + 80 + 8) * ns
    field = lambda at, k: float(s[at + 8 * k: at + 8 * k + 8])  # noqa: E731
    return [(field(o, k), field(o + 8 * ns, k), field(o + 16 * ns, k), field(o + 24 * ns, k)) for k in range(ns)]


def reach_run(reach, *args):
    return subprocess.run([reach, "export", *args], capture_output=True, text=True)


def check_file(reach, base, fmt, x, srate, names, events):
    out = base + "." + fmt
    r = reach_run(reach, "--recording", base + ".json", "--format", fmt, "--out", out, "--subject", "S07")
    check(r.returncode == 0, "%s: reach export exited %d: %s" % (out, r.returncode, r.stderr))
    if r.returncode != 0:
        return
    raw = {"gdf": mne.io.read_raw_gdf, "edf": mne.io.read_raw_edf, "bdf": mne.io.read_raw_bdf}[fmt](out, preload=True)
    n = x.shape[1]
    check(raw.info["sfreq"] == srate, "%s: MNE rate %r, written %r" % (out, raw.info["sfreq"], srate))
    check(raw.ch_names == names, "%s: MNE channels %s, written %s" % (out, raw.ch_names, names))
    got = raw.get_data()
    padded = got.shape[1] - n
    check(padded == 0 if fmt == "gdf" else 0 <= padded < srate, "%s: %d samples for %d written" % (out, got.shape[1], n))
    want = x.astype(np.float64) * 1e-6
    err = np.abs(got[:, :n] - want)
    if fmt == "gdf":
        # float32 samples; MNE 1.3 scales them in float32 (float32 array x float64 scalar).
        bound = np.abs(want) * 2.0 ** -23 + 1e-30
        worst = (err / bound).max()
        check(worst <= 1.0, "%s: error %.3g of a float32 step" % (out, worst))
        detail = "max |error| %.3g V (%.2f float32 ulp)" % (err.max(), worst)
    else:
        scales = edf_scales(out)[:len(names)]
        steps = np.array([(pmax - pmin) / (dmax - dmin) * 1e-6 for pmin, pmax, dmin, dmax in scales])
        worst = (err.max(axis=1) / (steps / 2)).max()
        check(worst <= 1.0 + 1e-6, "%s: error %.6f of half a digital step" % (out, worst))
        check(all(pmax >= np.abs(x[k]).max() and pmin == -pmax for k, (pmin, pmax, _, _) in enumerate(scales)),
              "%s: physical ranges %s do not hold the data" % (out, scales))
        if padded:
            check(np.abs(got[:, n:]).max() == 0.0, "%s: the padding is not zero" % out)
        detail = "max |error| %.3g V (%.4f of half a step)" % (err.max(), worst)
    # Markers: (sample, description, duration in samples), sorted.
    want_ev = sorted((s, str(c) if fmt == "gdf" or not lab else lab, max(d, 1) if fmt == "gdf" else d)
                     for s, c, d, lab in events)
    got_ev = sorted((int(round(a["onset"] * srate)), a["description"], int(round(a["duration"] * srate)))
                    for a in raw.annotations)
    check(got_ev == want_ev, "%s: annotations\n  %s\nwritten\n  %s" % (out, got_ev, want_ev))
    onset_err = max(abs(a["onset"] * srate - round(a["onset"] * srate)) for a in raw.annotations)
    check(onset_err < 1e-3, "%s: an onset is %.3g samples off a sample" % (out, onset_err))
    print("%s: %s Hz, %d channels %s, %d samples (+%d padding), %s, %d markers at their samples (worst %.2g sample)"
          % (out, raw.info["sfreq"], len(raw.ch_names), ",".join(raw.ch_names), n, padded, detail, len(got_ev), onset_err))


def main(reach):
    tmp = tempfile.mkdtemp(prefix="reach-export-mne-")
    names = ["Pz", "PO3", "POz", "PO4", "O1", "Oz", "O2", "PO8"]
    # 10 560 samples at 512 Hz divide into records of 480 (0.9375 s): no padding anywhere.
    ev_a = [(0, 0x2003, 1024, "cue:3"), (1024, 0x2103, 3584, "flicker:3"), (1024, 0x8001, 0, ""),
            (5000, 33024, 0, "Label_00"), (5001, 7, 12, ""), (10559, 65535, 0, "")]
    xa = kept_recording(os.path.join(tmp, "a"), 512.0, 10560, names, ev_a, 1)
    # 5003 samples (a prime) at 250 Hz: GDF in records of 1 sample, EDF/BDF in 1 s records, padded.
    ev_b = [(0, 1, 250, "start"), (1234, 2, 0, ""), (5002, 3, 0, "last")]
    xb = kept_recording(os.path.join(tmp, "b"), 250.0, 5003, names[:3], ev_b, 2)
    for fmt in ("gdf", "edf", "bdf"):
        check_file(reach, os.path.join(tmp, "a"), fmt, xa, 512.0, names, ev_a)
        check_file(reach, os.path.join(tmp, "b"), fmt, xb, 250.0, names[:3], ev_b)

    # Usage errors: the program's form, exit 2.
    for args in ([], ["--format", "xdf", "--recording", "a.json", "--out", "x"], ["--recording", os.path.join(tmp, "a.json"), "--format", "gdf"],
                 ["--recording", "a.json", "--bids", tmp], ["--bids", tmp, "--db", "x.db", "--format", "gdf"]):
        r = reach_run(reach, *args)
        check(r.returncode == 2 and r.stderr.startswith("reach: error [cli.usage]: "),
              "reach export %s: exit %d, stderr %r" % (" ".join(args), r.returncode, r.stderr))
    # What a format cannot hold is refused by name, and no file is left.
    kept_recording(os.path.join(tmp, "c"), 512.0, 1024, names, [(5, 1, 0, "a\x14b")], 3)
    r = reach_run(reach, "--recording", os.path.join(tmp, "c.json"), "--format", "edf", "--out", os.path.join(tmp, "c.edf"))
    check(r.returncode == 2 and "recording event label" in r.stderr and not os.path.exists(os.path.join(tmp, "c.edf"))
          and not os.path.exists(os.path.join(tmp, "c.edf.part")), "a TAL separator in a label: exit %d, %r" % (r.returncode, r.stderr))
    if FAILURES:
        print("FAIL: %d checks failed" % len(FAILURES))
        sys.exit(1)
    subprocess.run(["rm", "-rf", tmp])
    print("PASS")


if __name__ == "__main__":
    main(sys.argv[1])
