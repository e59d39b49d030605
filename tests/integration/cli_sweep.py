"""`reach experiment --sweep brightness_ratio=1.2,2.5 --subjects 4 --seed 11 --json --out DIR`: a point
per value with the study's summary, the brightness accuracy clearly higher at 2.5 (at least 10
points), and the sweep's report with its figures."""
import json
import os
import shutil
import subprocess
import sys
import tempfile


def main(reach):
    out = tempfile.mkdtemp(prefix="reach-sweep-")
    try:
        p = subprocess.run([reach, "experiment", "--sweep", "brightness_ratio=1.2,2.5", "--subjects", "4", "--seed", "11",
                            "--json", "--out", out], capture_output=True, text=True, timeout=600)
        if p.returncode != 0:
            sys.exit("FAIL: reach experiment --sweep exited %d: %s" % (p.returncode, p.stderr[-1000:]))
        s = json.loads(p.stdout)["sweep"]
        points = s["points"]
        assert s["parameter"] == "brightness_ratio" and [x["value"] for x in points] == [1.2, 2.5], s
        for x in points:
            assert sorted(x["methods"]) == ["dav", "dv", "proposed"] and len(x["anova"]) == 8, x
            assert len(x["methods"]["proposed"]) == 8, x["methods"]["proposed"]
        low, high = points[0]["brightness_accuracy"], points[1]["brightness_accuracy"]
        print("brightness accuracy %.3f at 1.2, %.3f at 2.5; CCA %.3f and %.3f" % (
            low, high, points[0]["cca_accuracy"], points[1]["cca_accuracy"]))
        assert high >= low + 0.10, "brightness accuracy %.3f at 2.5 is not clearly above %.3f at 1.2" % (high, low)
        for f in ("sweep.md", "figures/sweep_metrics.svg", "figures/sweep_metrics.png", "figures/sweep_d_histograms.svg",
                  "figures/sweep_d_histograms.png"):
            assert os.path.exists(os.path.join(out, f)), "missing " + f
        md = open(os.path.join(out, "sweep.md")).read()
        assert "At which brightness accuracy the paper's orderings appear" in md, md[:500]
    except AssertionError as e:
        sys.exit("FAIL: %s" % e)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    print("PASS")


if __name__ == "__main__":
    main(sys.argv[1])
