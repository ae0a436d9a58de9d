#!/usr/bin/env python3
"""Per-arm, per-seed summary of pendulum search sweeps (SPEC section 8 measures).

usage: sweeps/search/analyse.py DB [--seeds]

An arm is a run's resolved config without its seed. For stationary runs:
learning trial L (first of 3 consecutive trials with t_up >= 10 s), retention
(fraction of trials 91-100 with t_up >= 10 s, learned seeds). For Figure 8
runs (switch_trial > 0): split of a21 signs at trial 50, reward on short trials
41-50, and on trials 181-200 the short and long success fractions and average
rewards, the long-reward change from long trials 51-70, and regime coverage at
trial 200 (short |a21| in [4, 14], long |a21| in [0.3, 2.5], one of each sign).
"""
import json, sqlite3, statistics, sys
from collections import defaultdict

db = sqlite3.connect(sys.argv[1])
show_seeds = "--seeds" in sys.argv
DEFAULTS = None


def arm_of(cfg):
    c = json.loads(cfg)
    seed = int(c.pop("seed"))
    c.pop("snapshot_trials", None)
    c.pop("trace_trials", None)
    return json.dumps(c, sort_keys=True), seed, c


runs = db.execute("SELECT run_id, config FROM runs WHERE status='done'").fetchall()
arms = defaultdict(list)
cfgs = {}
for rid, cfg in runs:
    key, seed, c = arm_of(cfg)
    arms[key].append((seed, rid))
    cfgs[key] = c

# The keys that differ between arms (to name them briefly).
flat = {}
for key, c in cfgs.items():
    f = {}
    for sec, v in c.items():
        if isinstance(v, dict):
            for k, x in v.items():
                f[f"{k}"] = x
        else:
            f[sec] = v
    flat[key] = f
allk = set().union(*[set(f) for f in flat.values()]) if flat else set()
vary = sorted(k for k in allk
              if len({json.dumps(f[k]) for f in flat.values() if f.get(k) is not None}) > 1)


def differs(f, k):
    return f.get(k) is not None


def name(key):
    f = flat[key]
    keep = [k for k in vary if differs(f, k) and k not in ("preset",) or k in ("agent", "modules")]
    keep = [k for k in keep if k in f and f[k] is not None]
    if f.get("preset") not in (None, "B1"):
        return f"preset={f['preset']} " + " ".join(
            f"{k}={f[k]}" for k in keep if k in ("tau", "control_cost", "modules", "tau_p"))
    return " ".join(f"{k}={f[k]}" for k in keep) or "(one arm)"


def trials(rid):
    return db.execute("SELECT trial, reward, condition, upright_time, steps FROM trials "
                      "WHERE run_id=? ORDER BY trial", (rid,)).fetchall()


def a21s(rid, trial):
    return [v for (v,) in db.execute("SELECT value FROM module_metrics WHERE run_id=? AND trial=? "
                                     "AND name='a21' ORDER BY module", (rid, trial))]


for key in sorted(arms, key=name):
    seeds = sorted(arms[key])
    f = flat[key]
    fig8 = int(f.get("switch_trial", 0) or 0) > 0
    rows = []
    for seed, rid in seeds:
        tr = trials(rid)
        up = [t[3] >= 10 for t in tr]
        L = next((k + 1 for k in range(len(up) - 2) if up[k] and up[k + 1] and up[k + 2]), None)
        if not fig8:
            ret = sum(up[90:100]) / 10 if len(up) >= 100 else None
            rows.append((seed, L, ret))
        else:
            T = tr[0][4] * 0.01
            a50 = a21s(rid, 50)
            neg = sum(a < 0 for a in a50)
            r4150 = statistics.mean(t[1] / T for t in tr[40:50])
            late = tr[180:200]
            sh = [t for t in late if t[2] == 0]
            lo = [t for t in late if t[2] == 1]
            lo_early = [t for t in tr[50:70] if t[2] == 1]
            s_up = sum(t[3] >= 10 for t in sh) / max(1, len(sh))
            l_up = sum(t[3] >= 10 for t in lo) / max(1, len(lo))
            s_r = statistics.mean(t[1] / T for t in sh) if sh else float("nan")
            l_r = statistics.mean(t[1] / T for t in lo) if lo else float("nan")
            dl = l_r - statistics.mean(t[1] / T for t in lo_early) if lo_early else float("nan")
            a200 = a21s(rid, len(tr))
            cov = (any(4 <= a <= 14 for a in a200) and any(-14 <= a <= -4 for a in a200)
                   and any(0.3 <= a <= 2.5 for a in a200) and any(-2.5 <= a <= -0.3 for a in a200))
            rows.append((seed, neg, len(a50), r4150, s_up, l_up, s_r, l_r, dl, cov, a200))
    if not fig8:
        Ls = [r[1] for r in rows if r[1]]
        rets = [r[2] for r in rows if r[1] and r[2] is not None]
        print(f"{name(key)}: learned {len(Ls)}/{len(rows)}, median L "
              f"{statistics.median(Ls) if Ls else '-'}, retention "
              f"{statistics.mean(rets) if rets else float('nan'):.2f}"
              f"  L: {' '.join(str(r[1]) if r[1] else '-' for r in rows)}")
        if show_seeds:
            print("   ret:", " ".join(f"{r[2]:.1f}" if r[1] else "-" for r in rows))
    else:
        n = len(rows)
        print(f"{name(key)}: both sides {sum(0 < r[1] < r[2] for r in rows)}/{n}, 2+2 "
              f"{sum(r[1] == 2 and r[2] == 4 for r in rows)}/{n}, short r41-50 "
              f"{statistics.mean(r[3] for r in rows):+.3f} | 181-200 short up "
              f"{statistics.mean(r[4] for r in rows):.2f} r {statistics.mean(r[6] for r in rows):+.3f},"
              f" long up {statistics.mean(r[5] for r in rows):.2f} r "
              f"{statistics.mean(r[7] for r in rows):+.3f} (d {statistics.mean(r[8] for r in rows):+.3f})"
              f", coverage {sum(r[9] for r in rows)}/{n}")
        if show_seeds:
            for r in rows:
                print(f"   seed {r[0]:2d}: split {r[1]}-{r[2]-r[1]} r41-50 {r[3]:+.2f} short up {r[4]:.1f}"
                      f" r {r[6]:+.2f} long up {r[5]:.1f} r {r[7]:+.2f} cov {int(r[9])} a21@end "
                      + " ".join(f"{a:+.2f}" for a in r[10]))
