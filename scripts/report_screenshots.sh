#!/usr/bin/env bash
# Screenshots of a report page in headless Chromium, for the docs.
#   scripts/report_screenshots.sh REPORT_DIR OUT_DIR [SECTION_ID[:HEIGHT]...]
# Takes one screenshot of the whole page (1240 px wide) and writes
# OUT_DIR/report-top.png (the page's top, 1000 px) and OUT_DIR/report-<id>.png
# for each section heading id (e.g. cl-chamber-sine; up to HEIGHT px, default
# 1400, or to the next section). Headless Chromium does not scroll to a
# fragment before its screenshot, so sections are found in the full page by
# their heading rules (the 1 px #bbb line under every h2, in the HTML's
# order). Palette-quantised so each file stays small.
# Needs `bash scripts/deps.sh --docs` (chromium, python3-pil).
set -euo pipefail
report=$(realpath "$1") out=$2
shift 2
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --force-device-scale-factor=1 \
  --virtual-time-budget=5000 --window-size=1240,16000 --screenshot="$tmp/page.png" \
  "file://$report/index.html" >/dev/null 2>&1
/usr/bin/python3 - "$report/index.html" "$tmp/page.png" "$out" "$@" <<'PY'
import os, re, sys
import numpy as np
from PIL import Image
html, page, out, wanted = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
im = Image.open(page).convert("RGB")
a = np.asarray(im).astype(int)
ids = re.findall(r'<h2(?: id="([^"]*)")?', open(html, encoding="utf-8").read())
# h2 rules: rows where most of the content width is #bbb.
rule = (np.abs(a - 0xBB).sum(axis=2) <= 6).sum(axis=1) > 0.6 * im.width
rows = [y for y in np.flatnonzero(rule) if y == 0 or not rule[y - 1]]
if len(rows) != len(ids):
    sys.exit(f"found {len(rows)} heading rules for {len(ids)} h2 headings; is the page complete?")
used = np.flatnonzero((a < 250).any(axis=2).any(axis=1))
bottom = int(used[-1]) + 20 if used.size else im.height


def write(name, y0, y1):
    crop = im.crop((0, max(0, y0), im.width, min(y1, bottom)))
    path = os.path.join(out, name)
    crop.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    print(f"{path}: {crop.width}x{crop.height}, {os.path.getsize(path) // 1024} KB")


write("report-top.png", 0, 1000)
for w in wanted:
    sid, _, h = w.partition(":")
    if sid not in ids:
        sys.exit(f"no section id '{sid}'; ids: {', '.join(i for i in ids if i)}")
    k = ids.index(sid)
    y0 = rows[k] - 42  # the heading text sits above its rule
    y1 = rows[k + 1] - 42 if k + 1 < len(rows) else bottom
    write(f"report-{sid}.png", y0, min(y1, y0 + int(h or 1400)))
PY
