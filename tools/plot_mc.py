#!/usr/bin/python3
"""plot_mc.py SUMMARY.csv OUT.png - the paper's Figure 3 from `openmotion mc`'s mc_summary.csv:
(a) s1 = eps-bar (accuracy, lower is better) and (b) s2 = 1/(eps-bar * tau-bar) (accuracy per
computing time, higher is better), bars per method grouped by noise strength.
Run with Debian's /usr/bin/python3 (python3-matplotlib)."""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: plot_mc.py SUMMARY.csv OUT.png")
    rows = list(csv.DictReader(open(sys.argv[1])))
    if not rows:
        sys.exit("plot_mc.py: %s has no rows" % sys.argv[1])
    strengths, filters = [], []
    for r in rows:
        if r["strength"] not in strengths:
            strengths.append(r["strength"])
        if r["filter"] not in filters:
            filters.append(r["filter"])
    val = {(r["strength"], r["filter"]): r for r in rows}
    factor = {r["strength"]: r["factor"] for r in rows}
    scen = rows[0]["scenario"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
    width = 0.8 / max(1, len(filters))
    for ax, key, title, log in (
        (axes[0], "s1_eps_mean_rad", "(a) s1 = mean eps (rad), lower is better", True),
        (axes[1], "s2", "(b) s2 = 1/(eps tau) (1/(rad s)), higher is better", True),
    ):
        for j, f in enumerate(filters):
            xs, ys, es = [], [], []
            for i, s in enumerate(strengths):
                r = val.get((s, f))
                if r is None:
                    continue
                xs.append(i - 0.4 + width * (j + 0.5))
                ys.append(float(r[key]))
                es.append(float(r["s1_std"]) if key == "s1_eps_mean_rad" else 0.0)
            # std over runs; on the log axis the lower bar is clipped at 90 % of the value
            yerr = [[min(e, 0.9 * y) for e, y in zip(es, ys)], es] if key == "s1_eps_mean_rad" else None
            ax.bar(xs, ys, width, label=f, yerr=yerr, capsize=2)
        ax.set_xticks(range(len(strengths)))
        ax.set_xticklabels(["%s (x%s)" % (s, factor[s]) for s in strengths])
        if log:
            ax.set_yscale("log")
        ax.set_title(title, fontsize=10)
        ax.grid(axis="y", alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    fig.suptitle("Monte-Carlo scores, scenario %s, %s runs per strength (paper Fig. 3)" % (scen, rows[0]["runs"]))
    fig.tight_layout()
    fig.savefig(sys.argv[2], dpi=110)


if __name__ == "__main__":
    main()
