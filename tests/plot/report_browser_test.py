#!/usr/bin/env python3
"""The HTML report of real fits, in a real browser (issue 20).

For each bundled log: `deflect fit LOG --html report.html`, then headless
Chromium at 1280 px loads the report with a probe script injected into a copy
(the report itself has no script). Fails when the page logs a console error or
throws, an image does not decode, any element is wider than the viewport
(content of a box that scrolls on its own excepted), the verdict, the
before/after figures or the next step are not on the first screen (1280 x 800),
a table cell holds JSON text, a table row is taller than half a screen, or a
number prints with more than 9 significant digits, a length (a "N mm" text
or a "(mm)" column that is not a standard error) with more than 3 decimals,
or a first-screen length not at exactly 0.001 mm. Keeps a first-screen and
a full-page screenshot and a PDF print under --artifacts.

Standard library only. Exit 77 (CTest: skipped) when chromium is missing,
unless DEFLECT_REQUIRE_BROWSER=1 or CI is set (then it fails).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

WIDTH, HEIGHT = 1280, 800

# Runs first: records errors; then on load measures the page and writes the
# result as JSON into <pre id="probe-result">, which --dump-dom returns.
PROBE_HEAD = r"""<script>
window.__probe_errors = [];
window.addEventListener('error', function (e) {
  window.__probe_errors.push('error: ' + (e.message || (e.target && e.target.outerHTML || '').slice(0, 120)));
}, true);
window.addEventListener('unhandledrejection', function (e) { window.__probe_errors.push('rejection: ' + e.reason); });
(function () {
  var orig = console.error;
  console.error = function () { window.__probe_errors.push('console.error: ' + Array.from(arguments).join(' ')); orig.apply(console, arguments); };
})();
</script>
"""

PROBE_TAIL = r"""<script>
window.addEventListener('load', function () {
  var vw = document.documentElement.clientWidth, vh = window.innerHeight;
  var r = {viewport: [window.innerWidth, vh], client_width: vw,
           scroll_width: document.documentElement.scrollWidth, page_height: document.documentElement.scrollHeight,
           errors: window.__probe_errors, images: [], too_wide: [], scroll_boxes: [], json_cells: [],
           tall_rows: [], first_screen: {}, digits: [], summary_mm: []};
  document.querySelectorAll('img').forEach(function (img, i) {
    r.images.push({i: i, complete: img.complete, w: img.naturalWidth, h: img.naturalHeight,
                   shown_w: img.getBoundingClientRect().width});
  });
  function scrollsOnItsOwn(el) {
    var s = getComputedStyle(el).overflowX;
    return (s === 'auto' || s === 'scroll' || s === 'hidden') && el.getBoundingClientRect().right <= vw + 0.5;
  }
  document.querySelectorAll('body *').forEach(function (el) {
    if (el.id === 'probe-result' || el.tagName === 'SCRIPT') return;
    var b = el.getBoundingClientRect();
    if (b.width === 0 && b.height === 0) return;
    if (b.right <= vw + 0.5 && b.left >= -0.5) return;
    for (var a = el.parentElement; a && a !== document.body; a = a.parentElement)
      if (scrollsOnItsOwn(a)) return;
    r.too_wide.push(el.tagName + (el.id ? '#' + el.id : '') + (el.className ? '.' + el.className : '') +
                    ' right=' + Math.round(b.right));
  });
  document.querySelectorAll('.table-wrap, pre').forEach(function (el) {
    if (el.scrollWidth > el.clientWidth + 1)
      r.scroll_boxes.push({id: el.id || '', section: (el.closest('section') || {}).id || '',
                           scroll: el.scrollWidth, client: el.clientWidth});
  });
  document.querySelectorAll('td').forEach(function (td) {
    var t = td.textContent.trim();
    if (/^[\[{]/.test(t) || /"\s*:/.test(t)) r.json_cells.push(t.slice(0, 80));
  });
  document.querySelectorAll('tr').forEach(function (tr) {
    var h = tr.getBoundingClientRect().height;
    if (h > vh / 2) r.tall_rows.push({h: Math.round(h), text: tr.textContent.trim().slice(0, 80)});
  });
  ['verdict', 'before-after', 'effects', 'next-step'].forEach(function (id) {
    var el = document.getElementById(id);
    if (!el) { r.first_screen[id] = null; return; }
    var b = el.getBoundingClientRect();
    r.first_screen[id] = {top: Math.round(b.top), bottom: Math.round(b.bottom)};
  });
  // Digits: no number outside the text report with more than 9 significant
  // digits (an angle of 172 deg at its standard error of 2e-5 deg has 9).
  var walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (var n = walker.nextNode(); n; n = walker.nextNode()) {
    if (n.parentElement.closest('pre, script')) continue;
    (n.textContent.match(/\d+\.\d+/g) || []).forEach(function (x) {
      if (x.replace('.', '').replace(/^0+/, '').length > 9) r.digits.push(x);
    });
  }
  // First screen: every length in mm at 0.001 mm (standard errors after a
  // plus-minus sign have their own two significant digits).
  var summary = document.getElementById('summary');
  if (summary) {
    var re = /(\u00b1\s*)?(-?\d+(?:\.\d+)?) mm/g, t = summary.textContent, mm;
    while ((mm = re.exec(t)) !== null)
      r.summary_mm.push({se: !!mm[1], text: mm[2]});
  }
  // Lengths anywhere: "N mm" and cells of a "(mm)" column at 0.001 mm at
  // most, standard errors (after a plus-minus sign, in an "s.e." or
  // "standard error" column) excepted.
  r.mm_digits = [];
  var walker2 = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT);
  for (var n2 = walker2.nextNode(); n2; n2 = walker2.nextNode()) {
    if (n2.parentElement.closest('pre, script')) continue;
    var re2 = /(\u00b1\s*)?-?\d+\.(\d+) mm\b/g, m2;
    while ((m2 = re2.exec(n2.textContent)) !== null)
      if (!m2[1] && m2[2].length > 3) r.mm_digits.push(m2[0]);
  }
  document.querySelectorAll('table').forEach(function (tb) {
    var heads = Array.from(tb.querySelectorAll('thead th')).map(function (th) { return th.textContent; });
    tb.querySelectorAll('tbody tr').forEach(function (tr) {
      Array.from(tr.children).forEach(function (td, c) {
        var h = heads[c] || '';
        if (h.indexOf('(mm)') < 0 || /s\.e\.|standard error|\u00b1/.test(h)) return;
        var m3 = td.textContent.match(/^-?\d+\.(\d+)$/);
        if (m3 && m3[1].length > 3) r.mm_digits.push(h + ': ' + td.textContent);
      });
    });
  });
  var out = document.createElement('pre');
  out.id = 'probe-result';
  out.style.display = 'none';
  out.textContent = JSON.stringify(r);
  document.body.appendChild(out);
});
</script>
"""


def find_chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


def chromium_cmd(chromium, profile, width, height, *extra):
    return [chromium, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
            "--disable-extensions", "--disable-background-networking", "--mute-audio",
            "--user-data-dir=" + profile, "--window-size=%d,%d" % (width, height),
            "--hide-scrollbars", "--force-device-scale-factor=1", *extra]


def run(cmd, timeout=300):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=timeout)


def check_report(name, report_html, report_json, chromium, artifacts, profile):
    failures = []
    html = open(report_html, encoding="utf-8").read()
    if "<script" in html:
        failures.append("the report itself has a <script>")
    n_data_images = html.count('src="data:image/png;base64,')

    harness = os.path.join(artifacts, name + "_probe.html")
    probed = html.replace("<head>\n", "<head>\n" + PROBE_HEAD, 1).replace("</body>", PROBE_TAIL + "</body>", 1)
    with open(harness, "w", encoding="utf-8") as f:
        f.write(probed)
    res = run(chromium_cmd(chromium, profile, WIDTH, HEIGHT, "--enable-logging=stderr", "--v=0",
                           "--virtual-time-budget=15000", "--dump-dom", "file://" + os.path.abspath(harness)))
    m = re.search(r'<pre id="probe-result"[^>]*>(.*?)</pre>', res.stdout, re.S)
    if not m:
        print(res.stderr[-3000:], file=sys.stderr)
        return ["probe did not report (chromium rc %d)" % res.returncode]
    text = m.group(1).replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", '"').replace("&amp;", "&")
    r = json.loads(text)
    console = [l for l in res.stderr.splitlines() if "CONSOLE" in l or "Uncaught" in l]

    print("[%s] viewport %s, page %d px tall, %d images, scroll width %d" %
          (name, r["viewport"], r["page_height"], len(r["images"]), r["scroll_width"]))
    print("[%s] first screen: %s" % (name, r["first_screen"]))
    print("[%s] boxes that scroll sideways: %s" % (name, r["scroll_boxes"] or "none"))

    if r["errors"] or console:
        failures.append("console errors: %s %s" % (r["errors"], console))
    if len(r["images"]) != n_data_images or n_data_images == 0:
        failures.append("%d <img> decoded of %d embedded" % (len(r["images"]), n_data_images))
    for im in r["images"]:
        if not (im["complete"] and im["w"] > 0 and im["h"] > 0):
            failures.append("image %d does not decode: %s" % (im["i"], im))
        elif im["shown_w"] > r["client_width"]:
            failures.append("image %d shown wider than the page: %s" % (im["i"], im))
    if r["scroll_width"] > r["client_width"]:
        failures.append("page scrolls sideways: scrollWidth %d > %d" % (r["scroll_width"], r["client_width"]))
    if r["too_wide"]:
        failures.append("elements wider than the viewport: %s" % r["too_wide"][:10])
    first_scroll = [b for b in r["scroll_boxes"] if b["section"] == "summary"]
    if first_scroll:
        failures.append("first-screen tables scroll: %s" % first_scroll)
    vh = r["viewport"][1]
    for k, b in r["first_screen"].items():
        if b is None:
            failures.append("#%s missing" % k)
        elif k != "effects" and not (b["top"] >= 0 and b["bottom"] <= vh):
            failures.append("#%s not on the first screen (%s, height %d)" % (k, b, vh))
    if r["json_cells"]:
        failures.append("JSON text in table cells: %s" % r["json_cells"][:5])
    if r["tall_rows"]:
        failures.append("table rows taller than half a screen: %s" % r["tall_rows"][:5])
    if r["digits"]:
        failures.append("numbers with more than 9 significant digits: %s" % r["digits"][:10])
    if r["mm_digits"]:
        failures.append("lengths with more than 3 decimals: %s" % r["mm_digits"][:10])
    bad_mm = [x["text"] for x in r["summary_mm"] if not x["se"] and not re.fullmatch(r"-?\d+\.\d{3}", x["text"])]
    if not r["summary_mm"] or bad_mm:
        failures.append("first-screen lengths not at 0.001 mm: %s (of %d)" % (bad_mm, len(r["summary_mm"])))

    # The verdict shown is REPORT.json's.
    rep = json.load(open(report_json))
    status = rep.get("verdict", {}).get("status")
    if status and ("verdict %s" % status) not in html:
        failures.append("verdict status %s not shown" % status)

    # Screenshots of the report itself (not the probe copy): the first screen
    # and the whole page; and its print.
    shot = os.path.join(artifacts, name + "_report_%d.png" % WIDTH)
    full = os.path.join(artifacts, name + "_report_%d_full.png" % WIDTH)
    pdf = os.path.join(artifacts, name + "_report.pdf")
    for path, h, flag in ((shot, HEIGHT, "--screenshot=" + shot),
                          (full, min(int(r["page_height"]), 16000), "--screenshot=" + full),
                          (pdf, HEIGHT, "--print-to-pdf=" + pdf)):
        if os.path.exists(path):
            os.remove(path)
        extra = [flag, "--virtual-time-budget=15000"]
        if path == pdf:
            extra.append("--no-pdf-header-footer")
        run(chromium_cmd(chromium, profile, WIDTH, h, *extra, "file://" + os.path.abspath(report_html)))
        if not os.path.exists(path) or os.path.getsize(path) == 0:
            failures.append("chromium wrote no %s" % path)
    if os.path.exists(shot):
        with open(shot, "rb") as f:
            head = f.read(24)
        if head[:8] != b"\x89PNG\r\n\x1a\n":
            failures.append("%s is not a PNG" % shot)
        else:
            w, h = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
            print("[%s] screenshot %s (%d x %d)" % (name, shot, w, h))
    if os.path.exists(pdf):
        pages = len(re.findall(rb"/Type\s*/Page[^s]", open(pdf, "rb").read()))
        print("[%s] print: %s (%d pages)" % (name, pdf, pages))
        if pages < 2:
            failures.append("print has %d page(s); sections start on their own pages" % pages)
    print("[%s] full page: %s" % (name, full))
    return failures


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--deflect", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--artifacts", required=True)
    ap.add_argument("--data", nargs="+", default=["two_effects", "clean"])
    a = ap.parse_args()

    chromium = find_chromium()
    if not chromium:
        msg = "chromium is not installed (Debian package chromium; scripts/deps.sh installs it)"
        if os.environ.get("DEFLECT_REQUIRE_BROWSER") == "1" or os.environ.get("CI"):
            print("FAIL: " + msg, file=sys.stderr)
            return 1
        print("SKIP: " + msg)
        return 77
    os.makedirs(a.artifacts, exist_ok=True)
    failures = []
    with tempfile.TemporaryDirectory(prefix="deflect_browser_") as tmp:
        profile = os.path.join(tmp, "profile")
        for name in a.data:
            log = os.path.join(a.source, "data", name, "log.csv")
            out = os.path.join(a.artifacts, name)
            os.makedirs(out, exist_ok=True)
            html, rep = os.path.join(out, "report.html"), os.path.join(out, "report.json")
            res = run([a.deflect, "fit", log, "--out", os.path.join(out, "comp.json"), "--report", rep,
                       "--html", html, "--quiet"], timeout=900)
            if res.returncode != 0:
                failures.append("[%s] deflect fit failed (%d): %s" % (name, res.returncode, res.stderr[-2000:]))
                continue
            failures += ["[%s] %s" % (name, f) for f in check_report(name, html, rep, chromium, a.artifacts, profile)]
    for f in failures:
        print("FAIL " + f, file=sys.stderr)
    print("artifacts in " + os.path.abspath(a.artifacts))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
