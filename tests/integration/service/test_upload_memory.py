"""Uploads in bounded memory: a 300 MB upload of random bytes (format=gdf) is refused with the
reader's error, and a valid 300 MB GDF is stored with its header read; the server's peak
resident memory (VmHWM) stays under 128 MiB through both. The bodies are streamed from files,
so the test's own memory does not matter."""
import json
import os
import subprocess

import requests

from reach_service import Server, check, run, scratch_dir

MIB = 1024 * 1024
SIZE = 300 * 1000 * 1000


def peak_rss_mib(srv):
    return srv.memory_kib("VmHWM") / 1024.0


def upload(srv, sid, path, fmt="gdf"):
    with open(path, "rb") as f:
        return requests.post(srv.base + "/api/v1/subjects/%d/recordings" % sid, data=f, params={"format": fmt},
                             headers={"Authorization": "Bearer " + srv.admin, "Content-Type": "application/octet-stream"},
                             timeout=600)


def valid_gdf(reach, work):
    """A 300 MB GDF: 9 channels of float32 for 8.3 M samples, written by `reach export`."""
    n = SIZE // (9 * 4)
    with open(os.path.join(work, "long.f32"), "wb") as f:
        block = bytes(9 * 4 * 4096)
        for _ in range(n // 4096):
            f.write(block)
        f.write(bytes(9 * 4 * (n % 4096)))
    meta = {"format_version": 1, "samples_file": "long.f32", "srate_hz": 512.0,
            "channel_names": ["Pz", "PO3", "POz", "PO4", "PO7", "O1", "Oz", "O2", "PO8"], "units": "uV",
            "n_samples": n, "status": "complete", "events": [{"sample": 512, "code": 8192, "duration_samples": 0, "label": "cue:0"}]}
    with open(os.path.join(work, "long.json"), "w") as f:
        json.dump(meta, f)
    out = os.path.join(work, "long.gdf")
    subprocess.run([reach, "export", "--recording", os.path.join(work, "long.json"), "--format", "gdf", "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    os.remove(os.path.join(work, "long.f32"))
    return out, n


def main(reach):
    with scratch_dir("reach-upload-mem-") as work:
        garbage = os.path.join(work, "garbage.gdf")
        with open(garbage, "wb") as f:
            for _ in range(SIZE // MIB):
                f.write(os.urandom(MIB))
        gdf, n = valid_gdf(reach, work)
        with Server(reach) as srv:
            sid = srv.create_subject(srv.admin, "BIG1")["id"]
            before = peak_rss_mib(srv)
            r = upload(srv, sid, garbage)
            check(r.status_code == 422 and r.json()["error"]["code"].startswith("data."), "garbage: %d %s" % (r.status_code, r.text[:300]))
            after_garbage = peak_rss_mib(srv)
            r = upload(srv, sid, gdf)
            check(r.status_code == 201, "valid GDF: %d %s" % (r.status_code, r.text[:300]))
            rec = r.json()
            check(rec["n_samples"] == n and rec["n_channels"] == 9 and rec["bytes"] == os.path.getsize(gdf), "stored %s" % rec)
            peak = peak_rss_mib(srv)
            print("server peak RSS: %.1f MiB before, %.1f after %d MB of random bytes (%s), %.1f after a %d MB GDF" % (
                before, after_garbage, SIZE // 1000000, r.status_code, peak, os.path.getsize(gdf) // 1000000))
            check(peak < 128, "the server's peak RSS reached %.1f MiB (limit 128)" % peak)
            left = os.listdir(os.path.join(srv.var, "uploads"))
            check(left == [], "partial uploads left: %s" % left)
            check(srv.stop() == 0, "exit code")


if __name__ == "__main__":
    run(main)
