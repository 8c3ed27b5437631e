#!/usr/bin/env python3
"""tools/mutate.py: mutation testing of dbw's core on the unit tests (make mutate).

Mutants come from universalmutator (PyPI, regexp-based, C/C++/Python rules),
installed by `make mutate` in its own venv ($(BUILD)/venv-mutate, from
tools/requirements-mutate.txt), so `make test`'s venv is unchanged.

The worktree's sources are never touched: every run copies the tracked files
into $(BUILD)/mutate/tree-J (one tree per job, built once, then incremental)
and writes each mutant there. Per mutant: the mutated file is written into the
tree, `make` rebuilds only what depends on it (the object, its library, the
module's unit test binaries), and the module's test binaries run one after the
other, each with a timeout. Outcome:
  invalid   the mutant does not compile (-Wall -Wextra -Werror included; a Python
            mutant: does not byte-compile)
  killed    a test binary exits non-zero, dies of a signal or times out (or, for a
            Python mutant that byte-compiles, the build that runs it fails)
  survived  every test binary of the module exits 0
score = killed / (killed + survived). The original is restored after each
mutant; an interrupted run leaves at most one mutant in a tree copy, which the
next run's sync overwrites.

Sampling is deterministic: the module's candidate mutants (those on the lines
of the listed functions) are shuffled with random.Random("SEED/MODULE") and
taken in that order until MAX of them built (invalid ones are passed over,
counted, at most 3*MAX). Same sources, tool version and seed: same mutants.

Writes $(BUILD)/mutate/survivors-<module>.txt (file:line, the original line
and the mutation), results-<module>.tsv (every mutant tried) and summary.txt
(the table printed at the end).
"""
import argparse
import concurrent.futures as cf
import difflib
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class Src:
    def __init__(self, path, funcs=None):
        self.path = path
        self.funcs = funcs  # None: the whole file


class Module:
    def __init__(self, name, what, srcs, tests):
        self.name, self.what, self.srcs, self.tests = name, what, srcs, tests


# module -> sources (and the functions mutated) -> the unit tests that exercise them
MODULES = [
    Module("e2e_codec", "E2E (counter, CRC, rx timeout) and codec",
           [Src("src/can/dbw_can_e2e.c"), Src("src/can/dbw_can_codec.c")],
           ["test_can_e2e", "test_can_codec", "test_can_port", "test_plant_core"]),
    Module("path", "path projection (windowed nearest point, point_at)",
           [Src("src/control/ctl_path.cpp",
                ["seg_of", "point_on_seg", "ctl_path_point_at", "ctl_path_tracker_reset",
                 "ctl_path_project"])],
           ["test_ctl_path", "test_sim"]),
    Module("qp_lgpc", "QP solver and the LGPC step",
           [Src("src/control/ctl_qp.cpp"),
            Src("src/control/ctl_lgpc.cpp",
                ["free_response", "check_input", "sync_steer_model", "ctl_lgpc_reset",
                 "ctl_lgpc_step", "ctl_lgpc_qp"])],
           ["test_ctl_qp", "test_ctl_lgpc", "test_ctl_loop"]),
    Module("kin_limits", "kinematic stage: config checks, limits, step (ctl_loop.cpp)",
           [Src("src/control/ctl_loop.cpp",
                ["check_loop_config", "ctl_kin_stage_create", "ctl_kin_stage_step",
                 "predict_horizon", "ctl_lookahead_check", "ctl_kin_stage_set_lookahead"])],
           # the stage's controller branches are also exercised by each controller's tests
           ["test_ctl_loop", "test_sim", "test_ctl_pursuit", "test_ctl_stanley", "test_ctl_pmpc"]),
    Module("sched_ceilings", "schedule ceilings (table check and schedgen.py's analysis)",
           [Src("src/sched/dbw_sched_table.c",
                ["dbw_sched_table_ceiling", "dbw_sched_table_validate"]),
            Src("tools/schedgen.py", ["assign_priorities", "analyse"])],
           ["test_sched_table", "test_sched_runtime"]),
    Module("mode", "gateway mode machine (enable handshake, stop/fault timeouts)",
           [Src("src/gateway/dbw_gw_mode.c")],
           ["test_gw_mode"]),
    Module("watchdogs", "PLC watchdogs of the plant (heartbeat, system and command timeouts)",
           [Src("hil/plant/dbw_plant_plc.c"),
            Src("hil/plant/dbw_plant_steer.c",
                ["dbw_plant_steer_on_cmd", "dbw_plant_steer_ready", "dbw_plant_steer_on_system",
                 "dbw_plant_steer_on_heartbeat", "dbw_plant_steer_step", "dbw_plant_steer_report"]),
            Src("hil/plant/dbw_plant_trac.c",
                ["dbw_plant_trac_on_speed_cmd", "dbw_plant_trac_on_tb_cmd", "speed_fresh", "tb_fresh",
                 "dbw_plant_trac_ready", "dbw_plant_trac_on_system", "dbw_plant_trac_on_heartbeat",
                 "dbw_plant_trac_step", "dbw_plant_trac_report"])],
           ["test_plant_plc", "test_plant_core"]),
]

print_lock = threading.Lock()

# One mutant's rebuild (an object, a library, a few test binaries; for schedgen.py the
# generated table too). Generous for a loaded 2-core machine; a Python mutant that hangs
# the generator is killed by it.
BUILD_TIMEOUT_S = 120


def log(msg):
    with print_lock:
        print(msg, flush=True)


def die(msg):
    print(f"mutate: {msg}", file=sys.stderr)
    sys.exit(2)


# ---- function line ranges ------------------------------------------------------------


def func_lines(path, text, names):
    """Line numbers (1-based) of the bodies of the named functions; every name must be found."""
    lines = text.split("\n")
    out = set()
    py = path.endswith(".py")
    for name in names:
        start = None
        if py:
            pat = re.compile(r"^def\s+" + re.escape(name) + r"\s*\(")
        else:
            pat = re.compile(r"^[A-Za-z_].*\b" + re.escape(name) + r"\s*\(")
        for i, l in enumerate(lines):
            if pat.match(l) and not l.rstrip().endswith(";"):
                start = i
                break
        if start is None:
            die(f"{path}: function {name} not found (update MODULES in tools/mutate.py)")
        end = None
        for j in range(start + 1, len(lines)):
            if py:
                if lines[j] and not lines[j][0].isspace() and not lines[j].startswith("#"):
                    end = j - 1
                    break
            elif lines[j].startswith("}"):
                end = j
                break
        if end is None:
            end = len(lines) - 1
        out.update(range(start + 1, end + 2))
    return out


# ---- the tree copies -----------------------------------------------------------------


def source_files():
    try:
        r = subprocess.run(["git", "-C", ROOT, "ls-files", "-co", "--exclude-standard"],
                           check=True, capture_output=True, text=True)
        files = [f for f in r.stdout.split("\n") if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for d, dirs, fs in os.walk(ROOT):
            rel = os.path.relpath(d, ROOT)
            dirs[:] = [x for x in dirs if not (rel == "." and x in ("build", ".git"))]
            files += [os.path.normpath(os.path.join(rel, f)) for f in fs]
    return sorted(f for f in files if not f.startswith("build/") and os.path.isfile(os.path.join(ROOT, f)))


def same(a, b):
    try:
        with open(a, "rb") as fa, open(b, "rb") as fb:
            return fa.read() == fb.read()
    except OSError:
        return False


def sync_tree(tree, files):
    """Make tree's sources equal to the worktree's. A changed file gets a fresh mtime (make
    rebuilds what depends on it), except the venv's requirements (never a reason to rebuild
    the shared venv). Files gone from the worktree are removed from the tree."""
    want = set(files)
    for f in files:
        src, dst = os.path.join(ROOT, f), os.path.join(tree, f)
        if same(src, dst):
            continue
        os.makedirs(os.path.dirname(dst), exist_ok=True)
        shutil.copyfile(src, dst)
        shutil.copymode(src, dst)
        if f.startswith("tools/requirements"):
            os.utime(dst, (946684800, 946684800))
    for d, dirs, fs in os.walk(tree):
        rel = os.path.relpath(d, tree)
        if rel == ".":
            dirs[:] = [x for x in dirs if x != "build"]
        for x in fs:
            r = os.path.normpath(os.path.join(rel, x))
            if r not in want:
                os.unlink(os.path.join(d, x))


class Tree:
    def __init__(self, path, venv):
        self.path, self.venv = path, venv

    def make(self, targets, jobs=1, timeout=BUILD_TIMEOUT_S):
        """(ok, why). On a timeout the whole process group (make, compilers, a generator a
        Python mutant made loop) is killed."""
        cmd = ["nice", "-n", "10", "make", "-C", self.path, "--no-print-directory", f"-j{jobs}",
               "BUILD=build", f"VENV={self.venv}"] + targets
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             errors="replace", start_new_session=True)
        try:
            out, errs = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            return False, f"build timeout ({timeout:.0f} s)"
        if p.returncode == 0:
            return True, ""
        err = [l for l in (errs + out).split("\n") if "error" in l.lower()]
        return False, (err[0] if err else (errs or out).strip().split("\n")[-1])[:300]

    def run_test(self, name, timeout):
        """(ok, why, seconds, output): ok when the binary exits 0 within timeout."""
        env = dict(os.environ, CMOCKA_MESSAGE_OUTPUT="TAP")
        t0 = time.monotonic()
        try:
            p = subprocess.Popen(["nice", "-n", "10", os.path.join(self.path, "build", "tests", name)],
                                 cwd=self.path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                 env=env, text=True, errors="replace", start_new_session=True)
        except OSError as e:
            return False, f"{name}: cannot run ({e})", 0.0, ""
        try:
            out, _ = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.communicate()
            return False, f"{name}: timeout ({timeout:.0f} s)", time.monotonic() - t0, ""
        dt = time.monotonic() - t0
        if p.returncode == 0:
            return True, "", dt, out
        first = next((l for l in out.split("\n") if l.startswith("not ok")), "")
        if p.returncode < 0:
            why = f"{name}: signal {-p.returncode}"
        else:
            why = f"{name}: exit {p.returncode}"
        return False, (why + (f" ({first.strip()})" if first else ""))[:300], dt, out


# ---- mutant generation -----------------------------------------------------------------


def generate(mutate_bin, work, mod, seed):
    """Candidates of module mod: dicts with file, line, orig, new, text (the mutant file)."""
    cands = []
    for s in mod.srcs:
        full = os.path.join(ROOT, s.path)
        with open(full, encoding="utf-8") as f:
            text = f.read()
        allowed = func_lines(s.path, text, s.funcs) if s.funcs else None
        gdir = os.path.join(work, "gen", mod.name, s.path.replace("/", "_"))
        shutil.rmtree(gdir, ignore_errors=True)
        os.makedirs(os.path.join(gdir, "out"))
        base = os.path.basename(s.path)
        with open(os.path.join(gdir, base), "w", encoding="utf-8") as f:
            f.write(text)
        ext = base.rsplit(".", 1)[-1]
        lang = {"c": "c", "cpp": "cpp", "py": "python"}[ext]
        cmd = [mutate_bin, base, lang, "--noCheck", "--mutantDir", "out"]
        if allowed is not None:
            with open(os.path.join(gdir, "lines.txt"), "w") as f:
                f.write("\n".join(str(n) for n in sorted(allowed)) + "\n")
            cmd += ["--lines", "lines.txt"]
        r = subprocess.run(cmd, cwd=gdir, capture_output=True, text=True)
        with open(os.path.join(gdir, "mutate.log"), "w") as f:
            f.write(r.stdout + r.stderr)
        if r.returncode != 0:
            die(f"universalmutator failed on {s.path} (see {gdir}/mutate.log)")
        orig_lines = text.split("\n")
        names = os.listdir(os.path.join(gdir, "out"))
        num = re.compile(r"\.mutant\.(\d+)\.")
        for n in sorted(names, key=lambda x: int(num.search(x).group(1))):
            with open(os.path.join(gdir, "out", n), encoding="utf-8") as f:
                mt = f.read()
            ml = mt.split("\n")
            sm = difflib.SequenceMatcher(None, orig_lines, ml, autojunk=False)
            ops = [op for op in sm.get_opcodes() if op[0] != "equal"]
            if not ops:
                continue
            tag, i1, i2, j1, j2 = ops[0]
            line = i1 + 1
            old = " / ".join(x.strip() for x in orig_lines[i1:i2])
            new = " / ".join(x.strip() for x in ml[j1:j2])
            if allowed is not None and line not in allowed:
                continue
            cands.append(dict(file=s.path, line=line, orig=old, new=new, text=mt))
    cands.sort(key=lambda c: (c["file"], c["line"], c["new"]))
    random.Random(f"{seed}/{mod.name}").shuffle(cands)
    return cands


# ---- running ---------------------------------------------------------------------------


def test_targets(mod):
    return [f"build/tests/{t}" for t in mod.tests]


def run_mutant(tree, mod, cand, timeouts, keep_output=False):
    dst = os.path.join(tree.path, cand["file"])
    with open(dst, encoding="utf-8") as f:
        orig = f.read()
    t0 = time.monotonic()
    try:
        with open(dst, "w", encoding="utf-8") as f:
            f.write(cand["text"])
        outputs = []
        syntax_ok = True
        if cand["file"].endswith(".py"):  # a Python mutant "compiles" when it byte-compiles
            try:
                compile(cand["text"], cand["file"], "exec")
            except (SyntaxError, ValueError) as ex:
                syntax_ok, why = False, f"SyntaxError: {ex}"
        if syntax_ok:
            ok, why = tree.make(test_targets(mod))
        if not syntax_ok:
            res = ("invalid", why)
        elif not ok and cand["file"].endswith(".py"):
            # it byte-compiles but the build, which runs it (schedgen checks the table), fails
            res = ("killed", "build: " + why)
        elif not ok:
            res = ("invalid", why)
        else:
            res = ("survived", "")
            for t in mod.tests:
                passed, why, _, out = tree.run_test(t, timeouts[t])
                outputs.append((t, passed, out))
                if not passed:
                    res = ("killed", why)
                    break
    finally:
        with open(dst, "w", encoding="utf-8") as f:
            f.write(orig)
        now = time.time()
        os.utime(dst, (now, now))
    if keep_output:
        return res[0], res[1], time.monotonic() - t0, outputs
    return res[0], res[1], time.monotonic() - t0


def run_module(trees, mod, cands, nmax, jobs):
    """Evaluate cands in order; the result is the shortest prefix holding nmax built mutants
    (or 3*nmax invalid ones), whatever the order of completion."""
    results = {}
    inflight = {}
    nxt = 0
    cap_invalid = 3 * nmax
    free = list(trees)

    def counts():
        built = sum(1 for r in results.values() if r[0] != "invalid")
        inv = sum(1 for r in results.values() if r[0] == "invalid")
        return built, inv

    with cf.ThreadPoolExecutor(max_workers=jobs) as ex:
        while True:
            built, inv = counts()
            while free and nxt < len(cands) and built + len(inflight) < nmax and inv < cap_invalid:
                tr = free.pop()
                fut = ex.submit(run_mutant, tr, mod, cands[nxt], mod.timeouts)
                inflight[fut] = (nxt, tr)
                nxt += 1
            if not inflight:
                break
            done, _ = cf.wait(list(inflight), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                i, tr = inflight.pop(fut)
                free.append(tr)
                results[i] = fut.result()
                c = cands[i]
                log(f"  [{mod.name} {len(results):3d}] {results[i][0]:8s} {c['file']}:{c['line']}: "
                    f"{c['orig'][:60]}  ==>  {c['new'][:60]}"
                    + (f"   [{results[i][1][:80]}]" if results[i][0] != "survived" else ""))
    # deterministic prefix
    out, built, inv = [], 0, 0
    for i in sorted(results):
        if built >= nmax or inv >= cap_invalid:
            break
        out.append((cands[i], results[i]))
        if results[i][0] == "invalid":
            inv += 1
        else:
            built += 1
    return out


def run_hand_mutants(tree, mod, specs, targets):
    """Each FILE:OLD=>NEW through the same build-and-test path as the sample; prints the
    outcome and the killing test's failures. Exit 0 when every mutant is killed."""
    all_killed = True
    for spec in specs:
        if ":" not in spec or "=>" not in spec:
            die(f"--mutant '{spec}': expected FILE:OLD=>NEW")
        path, rest = spec.split(":", 1)
        old, new = rest.split("=>", 1)
        with open(os.path.join(ROOT, path), encoding="utf-8") as f:
            text = f.read()
        n = text.count(old)
        if n != 1:
            die(f"--mutant: '{old}' occurs {n} times in {path} (must be exactly once)")
        line = text[:text.index(old)].count("\n") + 1
        cand = dict(file=path, line=line, orig=old, new=new, text=text.replace(old, new))
        res, why, dt, outs = run_mutant(tree, mod, cand, mod.timeouts, keep_output=True)
        print(f"mutant {path}:{line}: {old}  ==>  {new}")
        for t, passed, out in outs:
            print(f"  {t}: {'passed' if passed else 'FAILED'}")
            if not passed:
                for l in out.split("\n"):
                    if l.startswith("not ok") or (l.startswith("#") and ("error" in l or "rror:" in l)):
                        print(f"    {l.rstrip()}")
        print(f"  => {res.upper()}" + (f": {why}" if why else "") + f" ({dt:.1f} s)")
        all_killed = all_killed and res == "killed"
    tree.make(targets)  # the restored original again
    return 0 if all_killed else 1


def main(argv):
    ap = argparse.ArgumentParser(description="mutation testing of dbw's core on the unit tests")
    ap.add_argument("--modules", default="all",
                    help="comma-separated modules (default all): " + ",".join(m.name for m in MODULES))
    ap.add_argument("--max", type=int, default=40, help="built mutants per module (default 40; 0 = all)")
    ap.add_argument("--seed", default="1", help="sampling seed (default 1)")
    ap.add_argument("--jobs", type=int, default=1, help="mutants in parallel, one tree copy each (default 1)")
    ap.add_argument("--build", default="build", help="build directory of the worktree (default build)")
    ap.add_argument("--work", default=None,
                    help="where the tree copies and results go (default BUILD/mutate)")
    ap.add_argument("--list", action="store_true", help="list the modules, files and tests, and exit")
    ap.add_argument("--mutant", action="append", default=[], metavar="FILE:OLD=>NEW",
                    help="run one hand-written mutant instead of a sample (repeatable; OLD must "
                         "occur exactly once in FILE; --modules names the one module whose tests run)")
    a = ap.parse_args(argv)

    if a.list:
        for m in MODULES:
            print(f"{m.name:15s} {m.what}")
            for s in m.srcs:
                print(f"    {s.path}" + (f": {', '.join(s.funcs)}" if s.funcs else " (whole file)"))
            print(f"    tests: {' '.join(m.tests)}")
        return 0
    if a.jobs < 1 or a.max < 0:
        die("--jobs must be >= 1 and --max >= 0")
    byname = {m.name: m for m in MODULES}
    names = [m.name for m in MODULES] if a.modules == "all" else [x for x in a.modules.split(",") if x]
    for n in names:
        if n not in byname:
            die(f"unknown module '{n}' (known: {', '.join(byname)})")
    mods = [byname[n] for n in names]

    build = os.path.join(ROOT, a.build) if not os.path.isabs(a.build) else a.build
    venv = os.path.join(build, "venv")
    mutate_bin = os.path.join(build, "venv-mutate", "bin", "mutate")
    if not os.path.isdir(venv):
        die(f"{venv} missing: run make venv (or make mutate)")
    if not os.access(mutate_bin, os.X_OK):
        die(f"{mutate_bin} missing: run make mutate (installs tools/requirements-mutate.txt)")
    work = os.path.abspath(a.work) if a.work else os.path.join(build, "mutate")
    os.makedirs(work, exist_ok=True)
    t_start = time.monotonic()

    files = source_files()
    trees = []
    for j in range(a.jobs):
        path = os.path.join(work, f"tree-{j}")
        if j > 0 and not os.path.isdir(os.path.join(path, "build")) and os.path.isdir(
                os.path.join(work, "tree-0", "build")):
            shutil.copytree(os.path.join(work, "tree-0"), path, symlinks=True, dirs_exist_ok=True)
        os.makedirs(path, exist_ok=True)
        sync_tree(path, files)
        trees.append(Tree(path, venv))

    targets = sorted({t for m in mods for t in test_targets(m)})
    log(f"mutate: building {len(trees)} tree cop{'y' if len(trees) == 1 else 'ies'} under {work}")
    for tr in trees:
        ok, why = tr.make(targets, jobs=2, timeout=3600)
        if not ok:
            die(f"the unmutated tree {tr.path} does not build: {why}")
    # baseline: every test binary passes unmutated; its time sets the per-mutant timeout
    base = {}
    for t in sorted({t for m in mods for t in m.tests}):
        passed, why, dt, _ = trees[0].run_test(t, 300)
        if not passed:
            die(f"baseline: {why}: the unmutated suite must pass before mutants can be scored")
        base[t] = dt
    for m in mods:
        m.timeouts = {t: max(10.0, 10.0 * base[t]) for t in m.tests}

    if a.mutant:
        if len(mods) != 1:
            die("--mutant needs exactly one module in --modules (its tests are run)")
        return run_hand_mutants(trees[0], mods[0], a.mutant, targets)

    summary = []
    for m in mods:
        t0 = time.monotonic()
        cands = generate(mutate_bin, work, m, a.seed)
        nmax = a.max if a.max > 0 else len(cands)
        log(f"mutate: {m.name}: {len(cands)} candidate mutants, trying up to {nmax} that build "
            f"(seed {a.seed}); tests {' '.join(m.tests)}")
        res = run_module(trees, m, cands, nmax, a.jobs)
        k = sum(1 for _, r in res if r[0] == "killed")
        s = sum(1 for _, r in res if r[0] == "survived")
        inv = sum(1 for _, r in res if r[0] == "invalid")
        tmo = sum(1 for _, r in res if r[0] == "killed" and "timeout" in r[1])
        with open(os.path.join(work, f"results-{m.name}.tsv"), "w") as f:
            f.write("outcome\tfile:line\toriginal\tmutant\twhy\tseconds\n")
            for c, r in res:
                f.write(f"{r[0]}\t{c['file']}:{c['line']}\t{c['orig']}\t{c['new']}\t{r[1]}\t{r[2]:.1f}\n")
        with open(os.path.join(work, f"survivors-{m.name}.txt"), "w") as f:
            f.write(f"# {m.name}: {m.what}; seed {a.seed}, {len(res)} mutants tried, {s} survived "
                    f"(tests: {' '.join(m.tests)})\n")
            for c, r in res:
                if r[0] == "survived":
                    f.write(f"{c['file']}:{c['line']}: {c['orig']}  ==>  {c['new']}\n")
        summary.append((m.name, len(cands), len(res), k, s, inv, tmo, time.monotonic() - t0))

    for tr in trees:  # leave the copies built from the restored sources
        tr.make(targets, jobs=1)
    total = time.monotonic() - t_start
    lines = [f"{'module':15s} {'candidates':>10s} {'mutants':>7s} {'killed':>6s} {'survived':>8s} "
             f"{'invalid':>7s} {'score':>6s} {'time':>6s}"]
    for n, nc, nt, k, s, inv, tmo, dt in summary:
        score = f"{k / (k + s):.2f}" if k + s else "-"
        lines.append(f"{n:15s} {nc:10d} {nt:7d} {k:6d} {s:8d} {inv:7d} {score:>6s} {dt:5.0f}s"
                     + (f"  ({tmo} by timeout)" if tmo else ""))
    K = sum(x[3] for x in summary)
    S = sum(x[4] for x in summary)
    lines.append(f"{'all':15s} {'':10s} {sum(x[2] for x in summary):7d} {K:6d} {S:8d} "
                 f"{sum(x[5] for x in summary):7d} {(K / (K + S) if K + S else 0):6.2f} {total:5.0f}s")
    head = (f"# make mutate: seed {a.seed}, max {a.max} built mutants per module, jobs {a.jobs}; "
            f"score = killed / (killed + survived); survivors in {os.path.relpath(work, ROOT)}/survivors-<module>.txt")
    table = head + "\n" + "\n".join(lines) + "\n"
    with open(os.path.join(work, "summary.txt"), "w") as f:
        f.write(table)
    print(table, end="")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
