"""The reliability matrix of the live fleet; scripts/reliability runs it (see there).

Each part runs the real `hetpatrol` binary and measures from what it writes (the launch
report, the metrics CSV, /proc): nothing here is simulated. The results go to a Markdown
table, printed and, with --readme, written into README.md between the reliability markers.
"""

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXE = ROOT / "target" / "release" / "hetpatrol"
DOMAINS = iter(range(225, 233))


def pond_overrides(work: Path):
    """A hexagonal pond 200 m x 150 m of 5 m cells (40 x 30), vehicles at 2 m/s: a cell every
    2.5 s of wall time, so a minute of wall time is a mission."""
    lat0, lon0, dlat, dlon = -25.30, -57.35, 150 / 111_320, 200 / 100_640
    ring = [(0.25, 0), (0.75, 0), (1, 0.5), (0.75, 1), (0.25, 1), (0, 0.5), (0.25, 0)]
    pond = work / "pond.geojson"
    pond.write_text(json.dumps({"type": "Polygon", "coordinates": [
        [[lon0 + x * dlon, lat0 + y * dlat] for x, y in ring]]}))
    return [
        f"world_sim:map_file:={pond}",
        "world_sim:cell_size_m:=5.0",
        "world_sim:asv_starts:=[[15,20],[12,16],[18,24],[15,12]]",
        "world_sim:drone_starts:=[[15,28]]",
        "world_sim:asv_speed_mps:=2.0",
        "vehicle_timeout_s:=2.0",
    ]


def launch(work: Path, name: str, args, overrides, on_line=None):
    """Runs `hetpatrol launch`; returns (stdout lines, csv rows, wall seconds)."""
    csv = work / f"{name}.csv"
    cmd = [str(EXE), "launch", "--quiet", "--domain", str(next(DOMAINS))]
    cmd += ["--csv", str(csv), "--png", str(work / f"{name}.png")] + list(args)
    for o in overrides:
        cmd += ["-p", o]
    t0 = time.time()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True,
                         env={**os.environ, "HETPATROL_LOG": "warn"})
    lines = []
    for line in p.stdout:
        line = line.rstrip("\n")
        lines.append(line)
        if on_line:
            on_line(line)
    if p.wait() != 0:
        raise RuntimeError(f"{name}: launch failed:\n" + "\n".join(lines[-30:]))
    return lines, read_csv(csv), time.time() - t0


def read_csv(path: Path):
    text = path.read_text().splitlines()
    head = text[0].split(",")
    return [dict(zip(head, map(float, l.split(",")))) for l in text[1:] if l]


def link_runs(work: Path, rows):
    """The fleet over two hosts (launch --lake-host) under each fault."""
    faults = [
        ("loss 10%", ["8:loss=0.1", "50:clear"]),
        ("loss 30%", ["8:loss=0.3", "50:clear"]),
        ("loss 40%", ["8:loss=0.4", "50:clear"]),
        ("dup 10% + reorder 10%", ["8:dup=0.1,reorder=0.1", "50:clear"]),
        ("partition 30 s", ["15:down", "45:up"]),
    ]
    for label, link in faults:
        report = work / "report.json"
        args = ["--processes", "--lake-host", "--wall-time", "--duration", "60",
                "--estimator", "miopic", "--report", str(report)]
        for l in link:
            args += ["--link", l]
        _, csv, _ = launch(work, "link", args, pond_overrides(work))
        r = json.loads(report.read_text())
        d, k = r["delivery"] or {}, r["link"]
        rec = [x["recovered_after_s"] for x in r["recoveries"]]
        rows.append({
            "part": "link",
            "case": label,
            "load": "4 ASVs + 1 drone, 60 s wall, two hosts",
            "inputs": f'{k["offered"]} datagrams, {k["lost"] + k["blocked"]} dropped, '
                      f'{k["duplicated"]} repeated, {k["reordered"]} reordered',
            "lost": f'{d.get("missing", "?")} of {d.get("published", "?")} samples+snapshots '
                    f'({d.get("duplicates", "?")} repeats refused)',
            "recover": (f"{rec[0]:.1f} s after the heal" if rec and rec[0] is not None
                        else ("never" if rec else "-")),
        })
        print(rows[-1], flush=True)


def crash_run(work: Path, rows):
    """kill -9 one node of each kind in turn, restarted after 2 s (launch --respawn). Back
    means: an ASV or the drone counted online again; the estimator's RMSE as good as before
    the kill; the coordinator's coverage at 95% of before; the world's samples flowing (the
    ASV idleness falls)."""
    kills = [("/asv_1 asv", 12), ("/drone_0 drone_camera", 24), ("/ estimator", 36),
             ("/ coordinator", 48), ("/ world_sim", 60)]
    pids, killed, t0 = {}, {}, time.time()

    def on_line(line):
        f = line.split()
        if len(f) >= 5 and f[0] == "node" and f[3] == "pid":
            pids[f"{f[1]} {f[2]}"] = int(f[4])

    def killer():
        for node, at in kills:
            while time.time() - t0 < at:
                time.sleep(0.05)
            os.kill(pids[node], signal.SIGKILL)
            killed[node] = time.time()

    th = threading.Thread(target=killer)
    th.start()
    args = ["--processes", "--respawn", "--respawn-delay", "2", "--wall-time",
            "--duration", "76", "--estimator", "miopic"]
    lines, csv, _ = launch(work, "crash", args, pond_overrides(work), on_line)
    th.join()
    for node, at in killed.items():
        before = [r for r in csv if at - 3 <= r["stamp_s"] < at]
        after = [r for r in csv if r["stamp_s"] >= at]
        b = before[-1] if before else None
        if "asv" in node or "drone" in node:
            # Dropped once vehicle_timeout_s passed, then counted again.
            key, want = ("asvs_online", 4) if "asv" in node else ("drones_online", 1)
            gone = next((i for i, r in enumerate(after) if r[key] < want), None)
            back = None if gone is None else next(
                (r["stamp_s"] - at for r in after[gone:] if r[key] == want), None)
        elif "estimator" in node:
            # The first estimate of the restarted estimator (the RMSE moves again), as good as
            # the last one before the kill.
            back = next((r["stamp_s"] - at for r in after
                         if b and r["stamp_s"] > at + 2 and r["estimate_rmse"] != b["estimate_rmse"]
                         and r["estimate_rmse"] <= b["estimate_rmse"] + 1e-6), None)
        elif "coordinator" in node:
            # The restarted coordinator's metrics, its coverage recovered from the history.
            back = next((r["stamp_s"] - at for r in after
                         if b and r["stamp_s"] > at + 2 and r["coverage"] >= 0.95 * b["coverage"]),
                        None)
        else:
            # The restarted world's first sample: the ASV idleness falls again.
            back = next((q["stamp_s"] - at for p, q in zip(after, after[1:])
                         if q["stamp_s"] > at + 2 and q["mean_asv_idleness"] < p["mean_asv_idleness"]),
                        None)
        restarted = any(node in l and "(restart" in l for l in lines)
        rows.append({
            "part": "crash",
            "case": f"kill -9 {node.split()[1]} ({node.split()[0]})",
            "load": "4 ASVs + 1 drone, 76 s wall, one process per node",
            "inputs": "restarted" if restarted else "NOT restarted",
            "lost": "-",
            "recover": f"{back:.1f} s after the kill (2 s of it the restart delay)" if back is not None
                       else "never",
        })
        print(rows[-1], flush=True)


def order_run(rows):
    """Every start order of the node kinds: the integration test, 120 lockstep runs."""
    t0 = time.time()
    cmd = ["cargo", "test", "--offline", "--test", "integration", "--",
           "dds::every_start_order_of_the_node_kinds_gives_the_same_run", "--exact"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    rows.append({
        "part": "start order",
        "case": "all 120 orders of world, estimator, coordinator, ASVs, drone",
        "load": "default fleet, 16 lockstep events each",
        "inputs": "-",
        "lost": "identical to headless" if r.returncode == 0 else "FAILED",
        "recover": f"{time.time() - t0:.0f} s in all",
    })
    print(rows[-1], flush=True)


def rss_of_tree(pid: int) -> int:
    """Resident set of `pid` and its descendants, kB."""
    total, todo = 0, [pid]
    while todo:
        p = todo.pop()
        total += rss_of(p)
        try:
            with open(f"/proc/{p}/task/{p}/children") as f:
                todo += [int(c) for c in f.read().split()]
        except OSError:
            pass
    return total


def rss_of(pid: int) -> int:
    """Resident set of `pid` alone, kB (0 once it is gone)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            m = re.search(r"VmRSS:\s+(\d+)", f.read())
            return int(m.group(1)) if m else 0
    except OSError:
        return 0


def rss_of_nodes(pid: int) -> dict:
    """Resident set of each node process that `pid` started (`launch --processes`), kB, by
    namespace and node ("/asv_0 asv"), and of the launcher itself with the nodes it keeps in
    its own process, the monitor's among them ("launch")."""
    out = {}
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            children = [int(c) for c in f.read().split()]
    except OSError:
        return out
    for p in [pid] + children:
        try:
            with open(f"/proc/{p}/cmdline") as f:
                argv = f.read().split("\0")
            name = (f"{argv[argv.index('--ns') + 1]} {argv[argv.index('--node') + 1]}"
                    if "--node" in argv and "--ns" in argv else "launch")
            out[name] = rss_of(p)
        except (OSError, ValueError, IndexError):
            pass
    return out


def soak(work: Path, rows, seconds: float, estimator: str, label: str, processes=False):
    """The DDS fleet (threads, lockstep, the embedded lake) at --rtf 0 for about `seconds`:
    as many events as this machine runs in that time, RSS sampled every 6 s (printed every
    minute, the series written to target/reliability/soak-<estimator>.csv), then its final
    metrics against the headless fleet of the same seed and event count. With `processes`,
    one process per node, each node's RSS judged on its own as well (the series in
    soak-<estimator>-nodes.csv): which node holds what a growing total holds."""
    nodes = []

    def run(events, every=None):
        csv = work / "soak.csv"
        cmd = [str(EXE), "launch", "--quiet", "--rtf", "0", "--duration", "100000d",
               "--events", str(events), "--seed", "10000", "--estimator", estimator,
               "--domain", str(next(DOMAINS)), "--csv", str(csv), "--png", str(work / "soak.png")]
        cmd += ["--processes"] if processes else []
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                             env={**os.environ, "HETPATROL_LOG": "warn"})
        t0, samples, err = time.time(), [], []
        reader = threading.Thread(target=lambda: err.extend(p.stderr))
        reader.start()
        # RSS every tenth of `every` (a step shows when it happens), printed every `every`.
        step = every / 10 if every else None
        while p.poll() is None:
            time.sleep(0.5)
            if step and time.time() - t0 >= step * (len(samples) + 1):
                samples.append((time.time() - t0, rss_of_tree(p.pid)))
                if processes:
                    nodes.append((samples[-1][0], rss_of_nodes(p.pid)))
                if len(samples) % 10 == 0:
                    print(f"soak {label}: {samples[-1][0]:.0f} s, RSS "
                          f"{samples[-1][1] / 1024:.1f} MiB", flush=True)
        reader.join()
        if p.returncode != 0:
            raise RuntimeError(f"soak {label}: launch failed: {''.join(err[-20:])}")
        return time.time() - t0, samples, read_csv(csv), "".join(err)

    # The rate from two runs, so that the start (discovery, loading the model) does not count
    # against it: at 300 events a second a 2,000-event run is mostly its start.
    cal = 20000 if estimator == "miopic" else 2000
    short, _, _, _ = run(cal // 10)
    wall, _, _, _ = run(cal)
    rate = (cal - cal // 10) / max(wall - short, 1e-3)
    events = max(cal, int(rate * seconds))
    nodes.clear()
    wall, samples, csv, err = run(events, every=60 if seconds >= 600 else seconds / 10)
    series = ROOT / "target" / "reliability" / f"soak-{estimator}.csv"
    series.write_text("seconds,rss_kib\n" + "".join(f"{t:.1f},{kb}\n" for t, kb in samples))
    per_node = ""
    if processes:
        (ROOT / "target" / "reliability" / f"soak-{estimator}-nodes.csv").write_text(
            "seconds,node,rss_kib\n" + "".join(f"{t:.1f},{n},{kb}\n"
                                               for t, by in nodes for n, kb in sorted(by.items())))
        names = sorted({n for _, by in nodes for n in by})
        verdicts = {n: rss_verdict([(t, by[n]) for t, by in nodes if n in by], wall)
                    for n in names}
        for n in names:
            print(f"soak {label}: {n}: {verdicts[n]}", flush=True)
        # Every node that grows, by name; the rest as a count.
        grows = [f"{n} {v}" for n, v in verdicts.items() if v.startswith("grows")]
        per_node = ("; per node: " + ("; ".join(grows) if grows else "none grows") +
                    f" ({len(names) - len(grows)} of {len(names)} processes flat or falling)")
    rejected = len(re.findall(r"rejected a message", err))
    last = csv[-1]
    h = json.loads(subprocess.run(
        [str(EXE), "simulate", "--episodes", "1", "--steps", str(events), "--seed", "10000",
         "--json", "-p", "estimator:estimator:=miopic"],
        capture_output=True, text=True, check=True).stdout)
    # The random planners do not read the estimate: coverage and idleness are the same
    # whatever the estimator, and the headless miopic map is fast.
    d = max(abs(last["coverage"] - h["coverage_final"]),
            abs(last["mean_total_idleness"] - h["total_idleness_mean_final"]),
            abs(last["mean_asv_idleness"] - h["asv_idleness_mean_final"]))
    rows.append({
        "part": "soak",
        "case": label,
        "load": f"default fleet, lockstep at --rtf 0{', one process per node' if processes else ''}: "
                f"{events} events in {wall / 60:.0f} min ({events / wall:.0f}/s)",
        "inputs": f"{rejected} rejections logged",
        "lost": ("same final metrics as headless" if d < 1e-5
                 else f"final metrics differ from headless by {d:.2e}"),
        "recover": rss_verdict(samples, wall) + per_node,
    })
    print(rows[-1], flush=True)


def rss_verdict(samples, wall: float) -> str:
    """Whether RSS stayed flat after warm-up (the first fifth of the run), in words.

    The allocator hands pages back as the fleet's queues drain, so RSS swings by a tenth
    between samples a few seconds apart, and growth measured from one sample says more about
    where that sample fell in a swing than about the trend. A leak raises the whole series:
    so it compares the peaks of the first and the last quarter after warm-up, and states the
    least-squares trend over the whole of it; flat when both are within 5%, falling when
    both go down and one by more."""
    warm = [(t, kb) for t, kb in samples if t >= wall / 5]
    if len(warm) < 8:
        return "-"
    q = len(warm) // 4
    first, last = max(kb for _, kb in warm[:q]), max(kb for _, kb in warm[-q:])
    envelope = (last - first) / first
    ts, kbs = [t for t, _ in warm], [kb for _, kb in warm]
    mt, mk = sum(ts) / len(ts), sum(kbs) / len(kbs)
    slope = (sum((t - mt) * (k - mk) for t, k in warm)
             / max(sum((t - mt) ** 2 for t in ts), 1e-9))
    trend = slope * (ts[-1] - ts[0]) / mk
    if abs(envelope) <= 0.05 and abs(trend) <= 0.05:
        verdict = "flat"
    elif envelope <= 0.05 and trend <= 0.05:
        verdict = "falls"
    else:
        verdict = "grows"
    return (f"{verdict}: RSS {min(kbs) / 1024:.0f}-{max(kbs) / 1024:.0f} MiB "
            f"after warm-up; peaks of its first and last quarter {first / 1024:.0f} -> "
            f"{last / 1024:.0f} MiB ({100 * envelope:+.1f}%), trend {100 * trend:+.1f}% "
            f"over {(ts[-1] - ts[0]) / 60:.0f} min")


def fuzz(rows, runs: int, targets: list):
    """The libFuzzer targets (scripts/fuzz; all of them unless named), when nightly and
    cargo-fuzz are here."""
    have = subprocess.run(["cargo", "+nightly", "fuzz", "--version"], capture_output=True)
    if have.returncode != 0:
        rows.append({"part": "fuzz", "case": "cargo fuzz", "load": "-",
                     "inputs": "not run: no nightly toolchain with cargo-fuzz", "lost": "-",
                     "recover": "-"})
        return
    out = subprocess.run([str(ROOT / "scripts" / "fuzz"), *targets], capture_output=True, text=True,
                         env={**os.environ, "RUNS": str(runs)}).stdout
    for line in out.splitlines():
        f = [c.strip() for c in line.strip("|").split("|")]
        if len(f) == 5 and f[1].isdigit():
            rows.append({"part": "fuzz", "case": f"target {f[0]}", "load": f"{f[2]} s",
                         "inputs": f"{f[1]} inputs", "lost": f"{f[4]} crashes",
                         "recover": "-"})


def kept_rows(store: Path, part: str, keep) -> list:
    """The rows of `part` from the run before that `keep` accepts (none without one)."""
    before = store / f"{part}.json"
    if not before.exists():
        return []
    return [r for r in json.loads(before.read_text())["rows"] if keep(r)]


def table(rows):
    out = ["| part | case | load held | faults / bad inputs | messages lost | time to recover / RSS |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f'| {r["part"]} | {r["case"]} | {r["load"]} | {r["inputs"]} | {r["lost"]} | {r["recover"]} |')
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--parts", default="link,crash,order,soak,fuzz",
                    help="comma-separated parts to run; 'none' runs nothing and prints (or, with "
                         "--readme, writes) the table of the parts run before")
    ap.add_argument("--soak", type=float, default=3600, help="soak seconds (miopic)")
    ap.add_argument("--vae-soak", type=float, default=3600,
                    help="soak seconds with the VAE (at its 3 events a second the bounded "
                         "histories take some 20 minutes to fill)")
    ap.add_argument("--soak-processes", action="store_true",
                    help="soak one process per node, each node's RSS judged on its own too")
    ap.add_argument("--fuzz-runs", type=int, default=1_000_000)
    ap.add_argument("--fuzz-targets", default="",
                    help="comma-separated libFuzzer targets (default: every one); the rows of "
                         "targets not named are kept from the run before")
    ap.add_argument("--readme", action="store_true", help="write the table into README.md")
    a = ap.parse_args()
    parts = [p for p in a.parts.split(",") if p and p != "none"]
    # Each part's rows are kept, so that parts run at different times make one table.
    store = ROOT / "target" / "reliability"
    store.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as d:
        work = Path(d)
        for part in parts:
            rows = []
            if part == "link":
                link_runs(work, rows)
            elif part == "crash":
                crash_run(work, rows)
            elif part == "order":
                order_run(rows)
            elif part == "soak":
                # --soak 0 or --vae-soak 0 skips that run and keeps its row from the run before.
                ran = []
                per = ", per node" if a.soak_processes else ""
                if a.soak > 0:
                    soak(work, rows, a.soak, "miopic", f"{a.soak / 60:.0f} min, miopic{per}",
                         a.soak_processes)
                    ran.append(f"miopic{per}")
                if a.vae_soak > 0:
                    soak(work, rows, a.vae_soak, "vae",
                         f"{a.vae_soak / 60:.0f} min, shipped VAE-UNet{per}", a.soak_processes)
                    ran.append(f"VAE-UNet{per}")
                rows = kept_rows(store, part,
                                 lambda r: not any(r["case"].endswith(k) for k in ran)) + rows
            elif part == "fuzz":
                named = [t for t in a.fuzz_targets.split(",") if t]
                fuzz(rows, a.fuzz_runs, named)
                if named:
                    ran = {r["case"] for r in rows}
                    rows = kept_rows(store, part, lambda r: r["case"] not in ran) + rows
            else:
                sys.exit(f"unknown part {part!r} (link, crash, order, soak, fuzz)")
            (store / f"{part}.json").write_text(json.dumps(
                {"date": time.strftime("%Y-%m-%d"), "rows": rows}, indent=1))
    rows, dates = [], set()
    for part in ["link", "crash", "order", "soak", "fuzz"]:
        f = store / f"{part}.json"
        if f.exists():
            kept = json.loads(f.read_text())
            rows += kept["rows"]
            dates.add(kept["date"])
    t = table(rows)
    print(t)
    if a.readme:
        readme = ROOT / "README.md"
        text = readme.read_text()
        start, end = "<!-- reliability:start -->", "<!-- reliability:end -->"
        if start not in text:
            sys.exit("README.md has no reliability markers")
        body = (f"{start}\nMeasured by `scripts/reliability` on {', '.join(sorted(dates))} "
                f"({os.cpu_count()} cores):\n\n{t}\n\n")
        text = text[: text.index(start)] + body + text[text.index(end):]
        readme.write_text(text)


if __name__ == "__main__":
    main()
