"""``index.html`` of a report folder: every table, plot, episode sheet and video on one offline page.

The page is built from what the folder already holds: ``index.md`` (the tables and plots, rendered
with markdown-it), every ``episodes.csv`` under it (the episode gallery, with the sheets and videos
the visuals stage wrote beside them), ``provenance.json`` and a list of every file. Nothing is
fetched from the network: styles and the gallery's filter script are inline, images and videos
are relative links, so the folder can be copied or opened from a file manager. Clicking a table
cell filters the gallery to that cell's episodes (its row's variant or method, its column's or
row's task, the failure category it names); ``index.html#episodes?task=tbl&outcome=failure`` opens
the page with the gallery filtered so.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import pandas as pd
from markdown_it import MarkdownIt

from collabot.artifacts import atomic_write_text
from collabot.report.table3 import PAPER_TASKS
from collabot.study_options import slug

MAX_GALLERY_DEPTH = 3  # episodes.csv files this deep under the folder join the gallery

_STYLE = """
body{font-family:system-ui,sans-serif;margin:0 auto;max-width:1200px;padding:1em 2em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1em;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .5em;text-align:left}th{background:#f2f2f2}
td.linked{cursor:pointer;color:#0645ad}td.linked:hover{background:#eef}
img{max-width:100%}nav a{margin-right:1em}
#gallery .filters select{margin-right:1em}
.cards{display:grid;grid-template-columns:repeat(auto-fill,minmax(260px,1fr));gap:.8em}
.card{border:1px solid #ccc;border-radius:6px;padding:.5em;font-size:.85em}
.card.success{border-left:6px solid #2a2}.card.failure{border-left:6px solid #c22}
.card img,.card video{width:100%}.hidden{display:none}
pre{background:#f7f7f7;padding:.5em;overflow:auto;font-size:.8em}
"""

_SCRIPT = r"""
(function () {
  const cards = Array.from(document.querySelectorAll('#gallery .card'));
  if (!cards.length) return;  // a report with no episodes: tables only
  const selects = Array.from(document.querySelectorAll('#gallery select'));
  const count = document.getElementById('shown');
  function apply() {
    let shown = 0;
    for (const card of cards) {
      const keep = selects.every(s => !s.value || card.dataset[s.name] === s.value);
      card.classList.toggle('hidden', !keep);
      if (keep) shown += 1;
    }
    count.textContent = shown + ' of ' + cards.length + ' episodes';
  }
  function filterTo(wanted, scroll) {
    for (const s of selects) {
      const value = wanted[s.name] || '';
      s.value = Array.from(s.options).some(o => o.value === value) ? value : '';
    }
    apply();
    const query = new URLSearchParams(Object.entries(wanted).filter(([, v]) => v)).toString();
    history.replaceState(null, '', '#episodes?' + query);
    if (scroll) document.getElementById('gallery').scrollIntoView();
  }
  selects.forEach(s => s.addEventListener('change', apply));
  const values = name => new Set(cards.map(c => c.dataset[name]));
  const tasks = values('task'), variants = values('variant'), categories = values('category');
  const aliases = JSON.parse(document.getElementById('task-aliases').textContent);
  const taskOf = text => tasks.has(text) ? text : (aliases[text] && tasks.has(aliases[text]) ? aliases[text] : '');
  for (const table of document.querySelectorAll('main table')) {
    const heads = Array.from(table.querySelectorAll('thead th')).map(th => th.textContent.trim());
    for (const row of table.querySelectorAll('tbody tr')) {
      const cells = Array.from(row.children);
      const rowTexts = cells.map(c => c.textContent.trim());
      const variant = rowTexts.find(t => variants.has(t)) || '';
      const rowTask = rowTexts.map(taskOf).find(t => t) || '';
      cells.forEach((cell, k) => {
        const text = rowTexts[k];
        const wanted = {variant: variant, task: taskOf(heads[k] || '') || rowTask};
        const category = Array.from(categories).find(c => c && text.includes(c));
        if (category) { wanted.category = category; wanted.outcome = 'failure'; }
        if (!wanted.variant && !wanted.task && !wanted.category) return;
        cell.classList.add('linked');
        cell.title = 'show these episodes';
        cell.addEventListener('click', () => filterTo(wanted, true));
      });
    }
  }
  // a link such as index.html#episodes?task=tbl&outcome=failure opens the gallery filtered
  const hash = location.hash.match(/^#episodes\?(.*)$/);
  if (hash) filterTo(Object.fromEntries(new URLSearchParams(hash[1])), true); else apply();
})();
"""


def write_html_report(folder: Path, title: str = "") -> Path:
    """Write ``<folder>/index.html`` from the folder's contents (atomically) and return its path."""
    folder = Path(folder)
    markdown = (folder / "index.md").read_text() if (folder / "index.md").is_file() else _all_markdown(folder)
    body = MarkdownIt("commonmark", {"html": False}).enable("table").render(markdown)
    heading = title or _first_heading(markdown) or folder.name
    episodes = gallery_frame(folder)
    sections = [f"<main>{body}{_plots(folder, markdown)}{_subreports(folder)}</main>",
                _gallery(episodes, folder) if len(episodes) else "", _provenance(folder), _files(folder)]
    aliases = {label: task for task, (label, *_rest) in PAPER_TASKS.items()}
    page = (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{html.escape(heading)}</title>"
            f"<style>{_STYLE}</style></head><body><nav><a href=\"#top\">tables</a>"
            + ("<a href=\"#gallery\">episodes</a>" if len(episodes) else "")
            + "<a href=\"#provenance\">provenance</a><a href=\"#files\">files</a></nav><div id=\"top\"></div>"
            + "".join(sections)
            + f"<script type=\"application/json\" id=\"task-aliases\">{json.dumps(aliases)}</script>"
            + f"<script>{_SCRIPT}</script></body></html>\n")
    return atomic_write_text(folder / "index.html", page)


def _all_markdown(folder: Path) -> str:
    return "\n\n".join(path.read_text() for path in sorted(folder.glob("*.md")))


def _first_heading(markdown: str) -> str:
    return next((line.lstrip("# ").strip() for line in markdown.splitlines() if line.startswith("#")), "")


def gallery_frame(folder: Path) -> pd.DataFrame:
    """Every episode row the folder's ``episodes.csv`` files hold, with the folder each came from.

    A study's top-level ``episodes.csv`` already holds every variant's rows (a ``variant`` column),
    so when the folder has one of those the per-variant copies below it are not read again.
    """
    top = folder / "episodes.csv"
    if top.is_file() and "variant" in pd.read_csv(top, nrows=0).columns:
        sources = [top]
    else:
        sources = sorted(p for p in folder.rglob("episodes.csv")
                         if len(p.relative_to(folder).parts) <= MAX_GALLERY_DEPTH + 1)
    frames = []
    for path in sources:
        frame = pd.read_csv(path)
        if {"task", "episode", "success"} <= set(frame.columns):
            source = path.parent.relative_to(folder).as_posix()
            if "variant" not in frame.columns:
                frame["variant"] = source if source != "." else ""
            frames.append(frame.assign(source=source))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _visual(folder: Path, source: str, variant: str, task: str, episode: int, suffix: str) -> str:
    """The relative path of an episode's sheet or video, if the visuals stage wrote one."""
    stem = f"{task}-{episode}{suffix}"
    places = [Path(source) / "episodes", Path(source) / "runs" / slug(variant) / "episodes"]
    return next((p.joinpath(stem).as_posix() for p in places if (folder / p / stem).is_file()), "")


def _gallery(episodes: pd.DataFrame, folder: Path) -> str:
    cards, options = [], {"variant": set(), "task": set(), "outcome": set(), "category": set()}
    for row in episodes.itertuples(index=False):
        variant, task, success = str(row.variant), str(row.task), bool(row.success)
        category = "" if success else str(row.failure_category)
        data = {"variant": variant, "task": task, "outcome": "success" if success else "failure",
                "category": category}
        for key, value in data.items():
            if value:
                options[key].add(value)
        sheet = _visual(folder, row.source, variant, task, int(row.episode), ".png")
        video = _visual(folder, row.source, variant, task, int(row.episode), ".mp4")
        reason = "" if success else html.escape(str(getattr(row, "failure_reason", "")))
        attributes = " ".join(f'data-{k}="{html.escape(v)}"' for k, v in data.items())
        media = (f'<video controls preload="none" src="{html.escape(video)}"></video>' if video else "") + \
                (f'<a href="{html.escape(sheet)}"><img loading="lazy" src="{html.escape(sheet)}" '
                 f'alt="episode sheet"></a>' if sheet else "")
        seed = getattr(row, "seed", "")
        cards.append(f'<div class="card {data["outcome"]}" {attributes}><b>{html.escape(task)} #{int(row.episode)}</b>'
                     f'{" · " + html.escape(variant) if variant else ""} · seed {seed} · '
                     f'<b>{"success" if success else html.escape(category)}</b>'
                     f'{"<br>" + reason if reason else ""}{_figures(row)}{media}</div>')
    selects = "".join(
        f'<label>{key} <select name="{key}"><option value="">all</option>'
        + "".join(f'<option value="{html.escape(v)}">{html.escape(v)}</option>' for v in sorted(values))
        + "</select></label>" for key, values in options.items() if values)
    return (f'<section id="gallery"><h2>Episodes</h2><div class="filters">{selects} <span id="shown"></span></div>'
            f'<div class="cards">{"".join(cards)}</div></section>')


def _figures(row: object) -> str:
    """A line of the checks' figures a reader looks at first."""
    parts = []
    for name, label, scale, unit in (("final_position_error_m", "pos err", 100, "cm"),
                                     ("max_slip_m", "slip", 100, "cm"), ("max_tilt_deg", "tilt", 1, "°"),
                                     ("chain_drift_deg", "chain", 1, "°")):
        value = getattr(row, name, math.nan)
        if isinstance(value, float) and math.isfinite(value):
            parts.append(f"{label} {scale * value:.1f} {unit}")
    return f'<br><small>{" · ".join(parts)}</small>' if parts else ""


def _plots(folder: Path, markdown: str) -> str:
    """The folder's own plots that its Markdown does not show already."""
    images = [p.name for p in sorted(folder.glob("*.png")) if f"({p.name})" not in markdown]
    figures = "".join(f'<figure><img src="{html.escape(name)}" alt="{html.escape(name)}">'
                      f'<figcaption>{html.escape(name)}</figcaption></figure>' for name in images)
    return f"<h2>Plots</h2>{figures}" if images else ""


def _subreports(folder: Path) -> str:
    """Links to the pages of the sections below (a paper report's ``table3/``, a study's runs)."""
    pages = sorted(p.relative_to(folder).as_posix() for p in folder.glob("*/index.html"))
    pages += sorted(p.relative_to(folder).as_posix() for p in folder.glob("runs/*/index.html"))
    items = "".join(f'<li><a href="{html.escape(page)}">{html.escape(page.removesuffix("/index.html"))}</a></li>'
                    for page in pages)
    return f"<h2>Sections</h2><ul>{items}</ul>" if pages else ""


def _provenance(folder: Path) -> str:
    path = folder / "provenance.json"
    if not path.is_file():
        return ""
    text = json.dumps(json.loads(path.read_text()), indent=2)
    return (f'<section id="provenance"><h2>Provenance</h2><details><summary>commit, configs, packages, '
            f'machine, run</summary><pre>{html.escape(text)}</pre></details></section>')


def _files(folder: Path) -> str:
    files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*")
                   if p.is_file() and p.name != "index.html")
    items = "".join(f'<li><a href="{html.escape(f)}">{html.escape(f)}</a></li>' for f in files)
    return (f'<section id="files"><h2>Files</h2><details><summary>{len(files)} files</summary><ul>{items}</ul>'
            '</details></section>')
