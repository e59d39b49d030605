"""The READMEs' commands, run as a reader would run them, and the READMEs' deterministic numbers,
recomputed.

Every fenced block of the READMEs below has an info string. `sh` blocks are run with bash -e -o
pipefail in a scratch folder that looks like a checkout (each top-level entry of the source
tree linked in, build/bin/reach the binary under test); a block fails the test on a non-zero
exit. An HTML comment on the line before a fence says how a block is run:

    <!-- readme-test: skip: WHY -->   not run (WHY is required: make test itself, a dev server)
    <!-- readme-test: server -->      run while `reach serve` runs on its defaults in that folder
                                      (port 0: the block's 127.0.0.1:8080 is the real port)
    <!-- readme-test: daemon -->      the block starts a server: it must print "reach: serving on",
                                      then SIGTERM must stop it with exit 0
    <!-- readme-test: slow -->        run only with --numbers (it takes tens of seconds; its output
                                      gives numbers the README states)
    <!-- readme-test: output -->      before a `text` block: the previous sh block's stdout, exactly

With --numbers, only the slow blocks run, and the figures the README states beside the command
that produced them are recomputed with that command (which must appear in the README as
written) and compared: the eval counts and tables, and the study table from the output of the
study's block.

Usage: readme_commands.py REACH SOURCE_DIR [--numbers]"""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

READMES = ["README.md", "sim/README.md", "db/README.md", "web/README.md", "proto/README.md",
           "server/eeg/SOURCES.md"]
MARKER = re.compile(r"^<!-- readme-test: (skip: .+|server|daemon|slow|output) -->$")
BLOCK_TIMEOUT_S = 600
failures = []


def fail(where, what):
    failures.append("%s: %s" % (where, what))
    print("FAIL %s: %s" % (where, what), flush=True)


def blocks_of(path):
    """(line, info, marker, text) of every fenced block; indented code blocks are reported."""
    lines = open(path, encoding="utf-8").read().split("\n")
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("```"):
            info = line[3:].strip()
            marker = None
            if i > 0 and lines[i - 1].startswith("<!-- readme-test"):
                m = MARKER.match(lines[i - 1])
                if not m:
                    fail("%s:%d" % (path, i), "malformed marker %r" % lines[i - 1])
                marker = m.group(1) if m else None
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append((i + 1, info, marker, "\n".join(lines[i + 1:j])))
            i = j + 1
            continue
        if line.startswith("    ") and re.match(r"^    (build/|make |cmake |ctest |curl |/usr/bin/|cd |tests/|scripts/)", line) \
                and (i == 0 or not lines[i - 1].strip()):
            fail("%s:%d" % (path, i + 1), "an indented command; put it in a fenced ```sh block so it is run")
        i += 1
    return out


def scratch_checkout(source, reach):
    d = tempfile.mkdtemp(prefix="reach-readme-")
    for name in os.listdir(source):
        if name.startswith("build") or name in ("var", ".git"):
            continue
        os.symlink(os.path.join(source, name), os.path.join(d, name))
    os.makedirs(os.path.join(d, "build", "bin"))
    os.symlink(os.path.abspath(reach), os.path.join(d, "build", "bin", "reach"))
    return d


def run_sh(text, cwd, where, env):
    t0 = time.time()
    try:
        p = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", text], cwd=cwd, env=env, capture_output=True,
                           text=True, timeout=BLOCK_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        fail(where, "still running after %d s" % BLOCK_TIMEOUT_S)
        return None
    if p.returncode != 0:
        fail(where, "exit %d\n--- stdout (end)\n%s\n--- stderr (end)\n%s" % (p.returncode, p.stdout[-2000:], p.stderr[-2000:]))
        return None
    print("ok   %s (%.1f s)" % (where, time.time() - t0), flush=True)
    return p.stdout


def start_server(reach, cwd, env):
    proc = subprocess.Popen([reach, "serve", "--port", "0"], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    deadline = time.time() + 30
    while time.time() < deadline:
        line = proc.stdout.readline()
        if line.startswith("reach: serving on http://"):
            return proc, int(line.strip().rsplit(":", 1)[1])
        if not line and proc.poll() is not None:
            break
    proc.kill()
    return None, None


def stop(proc, where):
    proc.send_signal(signal.SIGTERM)
    try:
        rc = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        rc = "none (killed after 30 s)"
    if rc != 0:
        fail(where, "the server's exit status after SIGTERM was %s" % rc)


def run_daemon(text, cwd, where, env):
    proc = subprocess.Popen(["bash", "-c", "exec " + text.strip()], cwd=cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    deadline, ok = time.time() + 30, False
    while time.time() < deadline:
        line = proc.stdout.readline()
        if line.startswith("reach: serving on"):
            ok = True
            break
        if not line and proc.poll() is not None:
            break
    if not ok:
        proc.kill()
        fail(where, "the server did not start (exit %s)" % proc.poll())
        return
    stop(proc, where)
    print("ok   %s (served, stopped by SIGTERM)" % where, flush=True)


def run_blocks(reach, source, env, slow_only):
    """Runs the blocks (the slow ones alone, or all the others); returns {block text: stdout}."""
    outputs = {}
    for readme in READMES:
        path = os.path.join(source, readme)
        if not os.path.exists(path):
            fail(readme, "missing (the list of READMEs in this test names it)")
            continue
        work = scratch_checkout(source, reach)
        last_stdout = None
        try:
            for line, info, marker, text in blocks_of(path):
                where = "%s:%d" % (readme, line)
                if not info:
                    fail(where, "a fenced block without an info string (sh, text, json, ...)")
                    continue
                if marker == "output":
                    if info != "text":
                        fail(where, "an output marker before a ```%s block" % info)
                    elif last_stdout is not None:
                        got = "\n".join(l.rstrip() for l in last_stdout.rstrip("\n").split("\n"))
                        want = "\n".join(l.rstrip() for l in text.rstrip("\n").split("\n"))
                        if got != want:
                            fail(where, "the command above printed\n%s\nbut the README shows\n%s" % (got, want))
                        else:
                            print("ok   %s (output as shown)" % where, flush=True)
                    continue
                if info != "sh":
                    continue
                last_stdout = None
                if marker and marker.startswith("skip: "):
                    print("skip %s: %s" % (where, marker[6:]), flush=True)
                    continue
                if (marker == "slow") != slow_only:
                    if not slow_only:
                        print("skip %s: slow (readme.numbers runs it)" % where, flush=True)
                    continue
                if marker == "daemon":
                    run_daemon(text, work, where, env)
                elif marker == "server":
                    proc, port = start_server(reach, work, env)
                    if proc is None:
                        fail(where, "reach serve did not start in %s" % work)
                        continue
                    last_stdout = run_sh(text.replace("127.0.0.1:8080", "127.0.0.1:%d" % port), work, where, env)
                    stop(proc, where)
                else:
                    last_stdout = run_sh(text, work, where, env)
                outputs[text] = last_stdout
        finally:
            shutil.rmtree(work, ignore_errors=True)
    return outputs


# --- the README's numbers, recomputed -------------------------------------------------------

def reach_json(reach, args, env):
    p = subprocess.run([reach] + args + ["--json", "--quiet"], capture_output=True, text=True, env=env, timeout=BLOCK_TIMEOUT_S)
    if p.returncode != 0:
        raise RuntimeError("reach %s: exit %d: %s" % (" ".join(args), p.returncode, p.stderr[-500:]))
    return json.loads(p.stdout)


def stated(readme, command, where):
    if command not in readme:
        fail(where, "the README no longer states the command `%s` beside these numbers" % command)


def check_eval_numbers(reach, readme, env):
    where, before = "README eval figures", len(failures)
    prose = re.sub(r"\s+", " ", readme)  # sentences wrap across lines
    stated(prose, "reach eval --protocol lin2007", where)
    m = re.search(r"count exactly: ((?:S\d \d+/\d+, )+S\d \d+/\d+) \(mean ([\d.]+) %", prose)
    if not m:
        return fail(where, "the per-subject counts of lin2007 are not where they were")
    r = reach_json(reach, ["eval", "--protocol", "lin2007"], env)
    got = ", ".join("S%d %d/%d" % (int(s["subject"]), s["correct"], s["n"]) for s in r["subjects"])
    if got != m.group(1) or "%.2f" % (100 * r["mean_accuracy"]) != m.group(2):
        fail(where, "lin2007 gives %s (mean %.2f %%); the README says %s (mean %s %%)" % (
            got, 100 * r["mean_accuracy"], m.group(1), m.group(2)))
    m = re.search(r"each whole session\s+instead of each window gives S6 (\d+) and S9 (\d+)", prose)
    r = reach_json(reach, ["eval", "--protocol", "lin2007", "--filter-scope", "session"], env)
    counts = {s["subject"]: s["correct"] for s in r["subjects"]}
    if not m or (counts["06"], counts["09"]) != (int(m.group(1)), int(m.group(2))):
        fail(where, "session-wide filtering gives S6 %d and S9 %d; README: %s" % (counts["06"], counts["09"], m and m.groups()))

    def mean(args):
        return "%.2f" % (100 * reach_json(reach, ["eval"] + args, env)["mean_accuracy"])

    stated(prose, "reach eval --offset OFFSET --window WINDOW", where)
    for row in re.finditer(r"^\| cue \+ ([\d.]+) s \| ([\d.]+) % \(README [\d.]+\) \| ([\d.]+) % \([\d.]+\) \|$", readme, re.M):
        off = row.group(1)
        for window, want in (("1", row.group(2)), ("2", row.group(3))):
            got = mean(["--offset", off, "--window", window])
            if got != want:
                fail(where, "plain CCA at cue + %s s, %s s: %s %%, README %s %%" % (off, window, got, want))
    rows = list(re.finditer(r"^\| cue \+ (\d) s, (\d) s \| ([\d.]+) % \| ([\d.]+) % \|$", readme, re.M))
    if len(rows) != 4:
        fail(where, "the FBCCA table has %d rows where it had 4" % len(rows))
    for row in rows:
        off, window = row.group(1), row.group(2)
        for method, want in (("cca", row.group(3)), ("fbcca", row.group(4))):
            got = mean(["--method", method, "--offset", off, "--window", window])
            if got != want:
                fail(where, "%s at cue + %s s, %s s: %s %%, README %s %%" % (method, off, window, got, want))
    m = re.search(r"both are near chance \(CCA\s+([\d.]+) %, FBCCA ([\d.]+) %\)", prose)
    if not m or (mean(["--offset", "0.14", "--window", "1"]), mean(["--method", "fbcca", "--offset", "0.14", "--window", "1"])) != m.groups():
        fail(where, "cue + 0.14 s, 1 s: the CCA/FBCCA figures differ from the README's %s" % (m and m.groups(),))
    m = re.search(r"costs little: ([\d.]+) % against ([\d.]+) %", prose)
    if not m or (mean(["--filtering", "causal"]), mean([])) != m.groups():
        fail(where, "causal vs zero-phase figures differ from the README's %s" % (m and m.groups(),))
    m = re.search(r"TRCA and eTRCA score ([\d.]+) % and ([\d.]+) %", prose)
    if not m or (mean(["--method", "trca"]), mean(["--method", "etrca"])) != m.groups():
        fail(where, "TRCA/eTRCA figures differ from the README's %s" % (m and m.groups(),))
    if len(failures) == before:
        print("ok   README eval figures recomputed", flush=True)


def check_study_numbers(readme, outputs):
    where, before = "README study table", len(failures)
    command = "build/bin/reach experiment --subjects 10 --seed 1 --out study/ --json"
    stated(readme, command, where)
    out = [o for text, o in outputs.items() if command in text]
    if not out or not out[0]:
        return fail(where, "the study's block `%s` did not run or printed nothing" % command)
    r = json.loads(out[0])["methods"]
    order = ("proposed", "dav", "dv")
    rows = {"single-target reaching time (s)": ("single_reaching_time_s", 1, "%.2f"),
            "multi-target reaching time (s; a failed trial counts as 200 s)": ("multi_reaching_time_s", 1, "%.1f"),
            "last-4 distance, single (px)": ("single_last4_distance_px", 1, "%.1f"),
            "failed single-target attempts per subject": ("failures", 1, "%.1f")}
    for label, (key, scale, fmt) in rows.items():
        m = re.search(r"^\| " + re.escape(label) + r" \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|", readme, re.M)
        if not m:
            fail(where, "no row %r with three figures" % label)
            continue
        got = tuple(fmt % (scale * r[k][key]) for k in order)
        if got != m.groups():
            fail(where, "%s: %s now, README %s" % (label, " / ".join(got), " / ".join(m.groups())))
    m = re.search(r"^\| successful deceleration \| (\d+) %", readme, re.M)
    got = "%.0f" % (100 * r["proposed"]["deceleration_success"])
    if not m or m.group(1) != got:
        fail(where, "deceleration %s %% now, README %s" % (got, m and m.group(1)))
    if len(failures) == before:
        print("ok   README study table recomputed", flush=True)


def main():
    reach, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    env = dict(os.environ)
    env.setdefault("REACH_DATA_DIR", os.path.abspath(os.path.join(source, "..", "shared", "data")))
    if "--numbers" in sys.argv:
        data = os.path.join(env["REACH_DATA_DIR"], "ssvep-exo-kalunga2016")
        if not os.path.isdir(data):
            print("FAIL: the real-EEG data set is missing: %s not found. Set REACH_DATA_DIR to the folder that holds "
                  "ssvep-exo-kalunga2016/." % data)
            sys.exit(1)
        readme = open(os.path.join(source, "README.md"), encoding="utf-8").read()
        outputs = run_blocks(reach, source, env, slow_only=True)
        try:
            check_eval_numbers(reach, readme, env)
        except RuntimeError as e:
            fail("README eval figures", str(e))
        check_study_numbers(readme, outputs)
    else:
        run_blocks(reach, source, env, slow_only=False)
    if failures:
        print("\n%d README problem(s)" % len(failures))
        sys.exit(1)
    print("PASS")


if __name__ == "__main__":
    main()
