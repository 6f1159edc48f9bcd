#!/usr/bin/python3
"""Identification report from `pneuma sysid --report DIR` data.

usage: /usr/bin/python3 reports/sysid_report.py DIR

Reads DIR/fit.json and the CSV files it names (runners/sysid/sysid_report_data.cc
documents them) and writes into DIR:
  pressure_<i>.png      per log (at most 6): measured vs predicted pressure (one-step,
                        and open-loop restarted from the measurement every horizon)
                        and pressure rate over time, with the command; the first
                        10 s of the held-out rows (all rows without holdout)
  areas.png             thinplate: stage-A port areas (1-sigma bars) vs command, the
                        fitted Gompertz shapes and the defaults
  steady_state.png      steady-state pressure vs command: the sweep data, the fitted
                        model's steady state and the defaults'
  error_histogram.png   open-loop prediction error at the horizon end, fitted vs defaults
  report.md, index.html tables (parameters, 1-sigma, residuals, validation) + figures
Prints the path of index.html. Exit 2: DIR/fit.json missing or unreadable.
Uses Debian's /usr/bin/python3 with python3-matplotlib and python3-numpy (Agg backend).
"""
import csv
import html
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MAX_LOG_FIGURES = 6
SERIES_SECONDS = 10.0


def read_csv(path):
    """Columns of a CSV with a header as float arrays (empty cells -> NaN); text columns stay strings."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    cols = {}
    for j, name in enumerate(header):
        vals = [r[j] if j < len(r) else "" for r in body]
        try:
            cols[name] = np.array([float(v) if v != "" else math.nan for v in vals])
        except ValueError:
            cols[name] = vals
    return cols


def fmt(x, digits=4):
    if x is None:
        return "-"
    if isinstance(x, float):
        if math.isnan(x) or math.isinf(x):
            return str(x)
        return f"{x:.{digits}g}"
    return str(x)


def pressure_figure(d, log, index, horizon_s):
    s = read_csv(os.path.join(d, log["series"]))
    if not s or len(s.get("t", [])) == 0:
        return None
    t = s["t"]
    keep = t <= t[0] + SERIES_SECONDS
    t = t[keep]
    fig, ax = plt.subplots(3, 1, figsize=(11, 8), sharex=True, gridspec_kw={"height_ratios": [3, 2, 1]})
    ax[0].plot(t, s["p_meas"][keep] / 1e3, "k.", ms=2, label="measured")
    ax[0].plot(t, s["p_one_step"][keep] / 1e3, "-", lw=0.9, color="tab:blue", label="one-step prediction")
    ax[0].plot(t, s["p_open_loop"][keep] / 1e3, "-", lw=0.9, color="tab:red",
               label=f"open loop, restarted every {horizon_s * 1e3:.0f} ms")
    ax[0].set_ylabel("p [kPa]")
    ax[0].legend(loc="best", fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[1].plot(t, s["p_dot_meas"][keep] / 1e6, "k.", ms=2, label="measured (finite difference)")
    ax[1].plot(t, s["p_dot_pred"][keep] / 1e6, "-", lw=0.9, color="tab:blue", label="model, from the measured p")
    ax[1].set_ylabel("dp/dt [MPa/s]")
    ax[1].legend(loc="best", fontsize=8)
    ax[1].grid(alpha=0.3)
    ax[2].step(t, s["u"][keep], where="post", color="tab:green", lw=0.9)
    ax[2].set_ylabel("u [V]")
    ax[2].set_xlabel("t [s]")
    ax[2].grid(alpha=0.3)
    fig.suptitle(f"{os.path.basename(log['source'])} ({log['kind']}): {log['series_part']} rows", fontsize=10)
    fig.tight_layout()
    name = f"pressure_{index}.png"
    fig.savefig(os.path.join(d, name), dpi=110)
    plt.close(fig)
    return name


def areas_figure(d, fit):
    if not fit.get("areas") or not fit.get("area_curves"):
        return None
    a = read_csv(os.path.join(d, fit["areas"]))
    c = read_csv(os.path.join(d, fit["area_curves"]))
    fig, ax = plt.subplots(figsize=(9, 5.5))
    ax.semilogy(c["u"], c["a_c_fit"], "-", color="tab:blue", label="a_c fitted (Gompertz)")
    ax.semilogy(c["u"], c["a_out_fit"], "-", color="tab:red", label="a_r + a_seal fitted")
    ax.semilogy(c["u"], c["a_c_default"], ":", color="tab:blue", label="a_c default")
    ax.semilogy(c["u"], c["a_out_default"], ":", color="tab:red", label="a_r default")
    for key, std, used, color, label in (("a_c", "log_std_c", "used_c", "tab:blue", "a_c per level (stage A)"),
                                         ("a_out", "log_std_out", "used_out", "tab:red", "a_out per level (stage A)")):
        u, val, s, ok = a["u"], a[key], a[std], a[used] > 0.5
        if ok.any():
            lo = val[ok] * (1 - np.exp(-s[ok]))
            hi = val[ok] * (np.exp(s[ok]) - 1)
            ax.errorbar(u[ok], val[ok], yerr=[lo, hi], fmt="o", ms=4, color=color, capsize=2, label=label)
        if (~ok).any():
            ax.semilogy(u[~ok], val[~ok], "x", color=color, alpha=0.5, label=f"{key} undetermined (not used)")
    ax.set_ylim(1e-12, 3e-6)
    ax.set_xlim(-2.5, 2.5)
    ax.set_xlabel("u [V]")
    ax.set_ylabel("port area [m^2]")
    ax.set_title("Port areas vs command (levels beyond +-2.5 V are off the axis)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="lower center", ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "areas.png"), dpi=110)
    plt.close(fig)
    return "areas.png"


def steady_figure(d, fit):
    c = read_csv(os.path.join(d, fit["steady_curve"]))
    fig, ax = plt.subplots(figsize=(9, 5.5))
    if fit.get("steady"):
        s = read_csv(os.path.join(d, fit["steady"]))
        ax.plot(s["u"], s["p"] / 1e3, ".", ms=1.5, color="0.5", label="sweep data")
    ax.plot(c["u"], c["p_fit"] / 1e3, "-", color="tab:blue", lw=1.5, label="fitted model, steady state")
    ax.plot(c["u"], c["p_default"] / 1e3, "--", color="tab:orange", lw=1.2, label="default constants")
    ax.set_xlim(-1.0, 1.0)
    ax.set_xlabel("u [V]")
    ax.set_ylabel("p [kPa]")
    ax.set_title(f"Steady state at p_c = {fit['mean_p_c'] / 1e3:.1f} kPa, p_r = {fit['mean_p_r'] / 1e3:.1f} kPa",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "steady_state.png"), dpi=110)
    plt.close(fig)
    return "steady_state.png"


def histogram_figure(d, fit):
    e = read_csv(os.path.join(d, fit["errors"]))
    if not e or len(e.get("model", [])) == 0:
        return None
    model = np.array(e["model"])
    err = np.asarray(e["error_kpa"], dtype=float)
    fig, ax = plt.subplots(figsize=(9, 5))
    finite = err[np.isfinite(err)]
    lim = max(1.0, float(np.percentile(np.abs(finite), 99.5))) if finite.size else 1.0
    bins = np.linspace(-lim, lim, 81)
    for name, color in (("default", "tab:orange"), ("fitted", "tab:blue")):
        x = err[(model == name) & np.isfinite(err)]
        if x.size:
            rms = math.sqrt(float(np.mean(x * x)))
            ax.hist(np.clip(x, -lim, lim), bins=bins, alpha=0.55, color=color, label=f"{name}: RMS {rms:.2f} kPa, n={x.size}")
    h = fit["headline"]
    ax.set_xlabel(f"open-loop error at {h['horizon_s'] * 1e3:.0f} ms [kPa]")
    ax.set_ylabel("windows")
    where = "training data (no holdout)" if fit["headline_on_training"] else "held-out data"
    ax.set_title(f"Prediction error at the horizon end, {where}: {fit['headline_logs']}", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "error_histogram.png"), dpi=110)
    plt.close(fig)
    return "error_histogram.png"


def stage_rows(fit):
    rows = []
    for st in fit["stages"]:
        for p in st["params"]:
            rows.append([st["name"], p["name"], fmt(p["value"], 6), fmt(p["std"], 3), "yes" if p["at_bound"] else ""])
    return rows


def stage_summary_rows(fit):
    return [[st["name"], st["residuals"], f"{fmt(st['rms'])} {st['unit']}", f"{fmt(st['initial_rms'])} {st['unit']}",
             st["iterations"], st["status"]] for st in fit["stages"]]


def validation_rows(fit):
    rows = []
    for lg in fit["logs"]:
        for part, key in (("training", "train"), ("held out", "heldout"), ("held out, defaults", "heldout_default")):
            e = lg[key]
            if e["one_step_count"] == 0:
                continue
            rows.append([os.path.basename(lg["source"]), lg["kind"], part, fmt(e["one_step_rmse_kpa"]),
                         fmt(e["open_loop_rmse_kpa"]), fmt(e["end_rmse_kpa"]), e["windows"]])
    return rows


def area_rows(d, fit):
    if not fit.get("areas"):
        return []
    a = read_csv(os.path.join(d, fit["areas"]))
    rel = lambda s: "n/d" if s > 10 else f"{100 * s:.2f}"  # noqa: E731
    return [[f"{u:+.3f}", f"{ac:.4e}", rel(sc), "yes" if uc > 0.5 else "", f"{ao:.4e}", rel(so), "yes" if uo > 0.5 else ""]
            for u, ac, sc, uc, ao, so, uo in zip(a["u"], a["a_c"], a["log_std_c"], a["used_c"], a["a_out"],
                                                 a["log_std_out"], a["used_out"])]


def md_table(headers, rows):
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def html_table(headers, rows):
    out = ["<table>", "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in headers) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in r) + "</tr>" for r in rows]
    out.append("</table>")
    return "\n".join(out)


CSS = """body { font-family: Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1150px; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; border-bottom: 2px solid #444; } h2 { font-size: 1.2em; margin-top: 1.8em; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; font-size: .88em; margin: .6em 0; } th, td { border: 1px solid #ccc; padding: .2em .5em; }
th { background: #f0f0f0; } pre { background: #f7f7f7; padding: .8em; font-size: .85em; overflow-x: auto; }
figure img { max-width: 100%; border: 1px solid #ddd; } figcaption { font-size: .85em; color: #555; }"""


def main(argv):
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    d = argv[0]
    try:
        with open(os.path.join(d, "fit.json")) as f:
            fit = json.load(f)
    except (OSError, ValueError) as e:
        print(f"sysid_report: error: cannot read {os.path.join(d, 'fit.json')}: {e}", file=sys.stderr)
        return 2
    horizon = fit["horizon_s"]
    figures = []  # (file, caption)
    for i, lg in enumerate(fit["logs"][:MAX_LOG_FIGURES]):
        name = pressure_figure(d, lg, i, horizon)
        if name:
            figures.append((name, f"Measured vs predicted pressure and pressure rate: {lg['source']} ({lg['kind']}), "
                                  f"first {SERIES_SECONDS:.0f} s of the {lg['series_part']} rows."))
    name = areas_figure(d, fit)
    if name:
        figures.append((name, "Port areas per command level (stage A, 1-sigma bars), fitted Gompertz shapes, defaults."))
    figures.append((steady_figure(d, fit), "Steady-state pressure vs command: sweep data, fitted model, defaults."))
    name = histogram_figure(d, fit)
    if name:
        figures.append((name, f"Open-loop prediction error at {horizon * 1e3:.0f} ms over every window, fitted vs default."))

    h, hd = fit["headline"], fit["headline_default"]
    where = "training data (no holdout)" if fit["headline_on_training"] else "held-out data"
    headline_rows = [["fitted", fmt(h["one_step_rmse_kpa"]), fmt(h["open_loop_rmse_kpa"]), fmt(h["end_rmse_kpa"]),
                      fmt(h["open_loop_max_abs_kpa"]), h["windows"]],
                     ["defaults", fmt(hd["one_step_rmse_kpa"]), fmt(hd["open_loop_rmse_kpa"]), fmt(hd["end_rmse_kpa"]),
                      fmt(hd["open_loop_max_abs_kpa"]), hd["windows"]]]
    hh = ["constants", "one-step RMSE [kPa]", f"{horizon * 1e3:.0f} ms open-loop RMSE [kPa]", "RMSE at horizon end [kPa]",
          "max abs error [kPa]", "windows"]
    sh = ["stage", "parameter", "value", "1-sigma", "at bound"]
    ssh = ["stage", "residuals", "RMS", "start RMS", "iterations", "status"]
    vh = ["log", "kind", "part", "one-step RMSE [kPa]", "open-loop RMSE [kPa]", "at horizon end [kPa]", "windows"]
    ah = ["u [V]", "a_c [m^2]", "1-sigma [%]", "in shapes", "a_out [m^2]", "1-sigma [%]", "in shapes"]
    arows = area_rows(d, fit)
    title = f"Identification report: {fit['model']} model"

    md = [f"# {title}", "", f"Headline, {where} ({fit['headline_logs']}):", "", md_table(hh, headline_rows), "",
          "## Stages", "", md_table(ssh, stage_summary_rows(fit)), "", md_table(sh, stage_rows(fit)), "",
          "1-sigma: nominal, sigma^2 (J^T J)^-1 at the optimum; ln-area parameters' 1-sigma is relative. "
          "Overlapping prediction windows share noise, so these are optimistic.", "",
          "## Validation per log", "", md_table(vh, validation_rows(fit)), ""]
    if arows:
        md += ["## Port areas per command level (stage A)", "", md_table(ah, arows), ""]
    if fit["notes"]:
        md += ["## Notes", ""] + [f"- {n}" for n in fit["notes"]] + [""]
    md += ["## Written parameters", "", "```yaml", fit["params_text"].rstrip(), "```", "", "## Figures", ""]
    md += [f"![{c}]({f})\n\n{c}\n" for f, c in figures]
    with open(os.path.join(d, "report.md"), "w") as f:
        f.write("\n".join(md) + "\n")

    body = [f"<h1>{html.escape(title)}</h1>", f"<p>Headline, {html.escape(where)} ({html.escape(fit['headline_logs'])}):</p>",
            html_table(hh, headline_rows), "<h2>Stages</h2>", html_table(ssh, stage_summary_rows(fit)),
            html_table(sh, stage_rows(fit)),
            "<p>1-sigma: nominal, sigma^2 (J^T J)^-1 at the optimum; ln-area 1-sigma is relative. Overlapping "
            "prediction windows share noise, so these are optimistic.</p>",
            "<h2>Validation per log</h2>", html_table(vh, validation_rows(fit))]
    if arows:
        body += ["<h2>Port areas per command level (stage A)</h2>", html_table(ah, arows)]
    if fit["notes"]:
        body += ["<h2>Notes</h2>", "<ul>"] + [f"<li>{html.escape(n)}</li>" for n in fit["notes"]] + ["</ul>"]
    body += ["<h2>Written parameters</h2>", f"<pre>{html.escape(fit['params_text'])}</pre>", "<h2>Figures</h2>"]
    body += [f'<figure><img src="{html.escape(f)}" alt="{html.escape(c)}"><figcaption>{html.escape(c)}</figcaption></figure>'
             for f, c in figures]
    page = f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{html.escape(title)}</title>" \
           f"<style>{CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n"
    index = os.path.join(d, "index.html")
    with open(index, "w") as f:
        f.write(page)
    print(index)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
