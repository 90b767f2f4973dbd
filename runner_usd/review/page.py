"""The batch review page: ``DIR/review/index.html``, one self-contained HTML file.

Built from the batch folder's ``summary.json`` (what ``runner-usd batch`` writes) and the media
each run left beside its USD files: one card per run with its movie, strobe, sheet and plots,
genes, scores and gait metrics beside the published human range of each (out-of-range values
flagged), failed runs with their reason; sorting and filtering by speed and β; a comparison view
that plays two runs' movies in sync. Relative paths only, no CDN, no external fonts or scripts:
it works from ``file://`` and from any static web server.

``index.html?selftest=1`` runs the page's own check after loading (images decoded, videos
loaded with their expected duration and playing, the comparison view starting both) and writes
the result as JSON into ``<pre id="selftest">`` — what the browser test reads.
"""

from __future__ import annotations

import html
import json
import os
from pathlib import Path

from .. import genes as gt
from ..errors import InputError
from ..files import atomic_write_bytes
from ..realism import METRICS, human_range_at

__all__ = ["build_page", "PAGE_DIR"]

PAGE_DIR = "review"
MEDIA = (("movie", "movie"), ("strobe", "strobe"), ("sheet", "contact sheet"),
         ("cm_plot", "CM (Fig. 13)"), ("angles_plot", "joint angles"),
         ("fitness_plot", "fitness history"))
SCORES = (("eval", "eval"), ("gamma", "γ"), ("effort", "E_r"))


def _num(v, digits=3):
    if isinstance(v, bool) or not isinstance(v, int | float):
        return "–"
    return f"{v:.{digits}g}" if abs(v) < 1000 else f"{v:.0f}"


def _metric_rows(speed, metrics: dict) -> list[dict]:
    rows = []
    for key, (label, unit, source) in METRICS.items():
        if key not in metrics:
            continue
        v = float(metrics[key])
        shown = 100 * v if unit == "m" else v
        rng = human_range_at(speed, key) if speed is not None else None
        if rng is not None and unit == "m":
            rng = (100 * rng[0], 100 * rng[1])
        shown_unit = {"m": "cm", "1": ""}.get(unit, unit)
        rows.append({"key": key, "label": label, "unit": shown_unit,
                     "value": shown, "range": rng, "source": source,
                     "out": rng is not None and not (rng[0] <= shown <= rng[1])})
    return rows


def _run_view(run: dict, page_dir: Path) -> dict:
    d = Path(run.get("dir") or "")
    files = run.get("files") or {}
    rel = {}
    for k, _ in MEDIA:
        if files.get(k) and (d / files[k]).exists():
            rel[k] = os.path.relpath(d / files[k], page_dir).replace(os.sep, "/")
    spec = run.get("run") or {}
    speed = spec.get("speed", (run.get("gene") or {}).get("speed"))
    beta = spec.get("beta")
    metrics = run.get("metrics") or {}
    fps = run.get("fps") or (spec.get("delivery") or {}).get("fps")
    frames = run.get("movie_frames")

    gene = run.get("gene") or {}
    gene = {n: gene[n] for n in gt.NAMES if n in gene}  # the gene table's order, as JSON sorts
    return {"name": run.get("name"), "status": run.get("status"), "reason": run.get("reason"),
            "speed": speed, "beta": beta, "scores": run.get("scores") or {},
            "gene": gene, "metrics": _metric_rows(speed, metrics),
            "media": rel, "fps": fps, "movie_frames": frames}


def build_page(batch_dir, summary: dict | None = None) -> Path:
    """Write ``batch_dir/review/index.html`` from its ``summary.json``; returns the path.

    Raises
    ------
    InputError
        No ``summary.json`` in ``batch_dir``, or one that is not a batch summary.
    """
    root = Path(batch_dir)
    if summary is None:
        p = root / "summary.json"
        try:
            summary = json.loads(p.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise InputError(f"{p}: no such file (not a batch folder: run runner-usd batch "
                             "first)") from None
        except (OSError, ValueError) as e:
            raise InputError(f"{p}: cannot read ({type(e).__name__})") from None
    if not isinstance(summary, dict) or not isinstance(summary.get("runs"), list):
        raise InputError(f"{root / 'summary.json'}: not a batch summary (no runs)")
    if not summary["runs"]:
        raise InputError(f"{root / 'summary.json'}: the batch has no runs")
    page_dir = root / PAGE_DIR
    page_dir.mkdir(parents=True, exist_ok=True)
    runs = [_run_view(r, page_dir) for r in summary["runs"]]
    text = _html(runs, summary)
    out = page_dir / "index.html"
    atomic_write_bytes(out, text.encode("utf-8"))
    return out


def _card(r: dict) -> str:
    e = html.escape
    m = r["media"]
    head = (f'<h2>{e(str(r["name"]))}</h2><p class="sub">{_num(r["speed"])} m/s · β '
            f'{_num(r["beta"])} · <span class="st {e(str(r["status"]))}">{e(str(r["status"]))}'
            "</span></p>")
    if r["status"] != "ok":
        return (f'<article class="card failed" data-name="{e(str(r["name"]))}" '
                f'data-speed="{r["speed"] or 0}" data-beta="{r["beta"] or 0}" '
                f'data-eval="1">{head}<p class="reason">{e(str(r["reason"] or ""))}</p></article>')
    media = []
    if "movie" in m:
        dur = (r["movie_frames"] / r["fps"]) if r["movie_frames"] and r["fps"] else ""
        media.append(f'<video class="video" src="{e(m["movie"])}" loop muted playsinline '
                     f'controls preload="auto" data-duration="{dur}"></video>')
    for k, label in MEDIA[1:]:
        if k in m:
            wide = ' class="wide"' if k in ("strobe", "sheet") else ""
            media.append(f'<figure{wide}><img src="{e(m[k])}" alt="{e(label)}" '
                         f'loading="eager"><figcaption>{e(label)}</figcaption></figure>')
    sc = "".join(f"<tr><th>{e(lab)}</th><td data-k=\"{k}\">{_num(r['scores'].get(k), 6)}</td>"
                 "</tr>" for k, lab in SCORES)
    def human(x):
        if x["range"] is None:
            return "–"
        lo, hi = x["range"]
        return f"{_num(lo)}–{_num(hi)} ({e(x['source'])}){' ✗' if x['out'] else ''}"

    met = "".join(
        f'<tr class="{"out" if x["out"] else ""}"><th>{e(x["label"])}</th>'
        f'<td data-k="{x["key"]}">{_num(x["value"])} {e(x["unit"])}</td>'
        f'<td class="rng">{human(x)}</td></tr>' for x in r["metrics"])
    genes = "".join(f"<tr><th>{e(k)}</th><td>{_num(v, 5)}</td></tr>"
                    for k, v in r["gene"].items())
    return (f'<article class="card" data-name="{e(str(r["name"]))}" data-speed="{r["speed"]}" '
            f'data-beta="{r["beta"]}" data-eval="{r["scores"].get("eval", 1)}">{head}'
            f'<div class="media">{"".join(media)}</div><div class="tables">'
            f'<table class="scores">{sc}</table><table class="metrics"><tr><th>gait</th>'
            f'<th>ours</th><th>human</th></tr>{met}</table><details><summary>genes</summary>'
            f"<table>{genes}</table></details></div></article>")


_CSS = """
body{font:14px/1.4 system-ui,sans-serif;margin:0;background:#f4f5f7;color:#222}
header{padding:12px 20px;background:#263238;color:#fff}header h1{margin:0;font-size:20px}
.controls{padding:10px 20px;display:flex;gap:16px;flex-wrap:wrap;align-items:center}
#cards{display:flex;flex-wrap:wrap;gap:14px;padding:0 20px 20px}
.card{background:#fff;border-radius:6px;padding:10px 14px;box-shadow:0 1px 3px #0002;
width:820px}.card h2{margin:0;font-size:16px}.sub{margin:2px 0 8px;color:#555}
.media{display:grid;grid-template-columns:repeat(3,1fr);gap:6px;margin-bottom:6px}
.media video,.media img{width:100%;display:block}.media .wide{grid-column:1/-1}
.media .video{grid-column:span 2}
figure{margin:0}figcaption{font-size:12px;color:#666}
.tables{display:flex;gap:12px;flex-wrap:wrap}table{border-collapse:collapse;font-size:13px}
th,td{padding:1px 6px;text-align:left}tr.out td{color:#b71c1c;font-weight:600}
.st.ok{color:#2e7d32}.st.failed{color:#b71c1c}.failed .reason{color:#b71c1c}
#compare{padding:0 20px 16px;display:none}#compare.on{display:block}
#compare video{width:49%;display:inline-block}#summary td,#summary th{border-bottom:1px solid #ddd}
#summary{margin:0 20px 14px;background:#fff}.hidden{display:none}
"""

_JS = r"""
const cards=[...document.querySelectorAll('#cards .card')];
const rows=[...document.querySelectorAll('#summary tbody tr')];
function apply(){
  const key=document.getElementById('sort').value;
  const lo=parseFloat(document.getElementById('smin').value||'-1e9');
  const hi=parseFloat(document.getElementById('smax').value||'1e9');
  const beta=document.getElementById('beta').value;
  const num=k=>el=>parseFloat(el.dataset[k]);
  const cmp=key==='name'?(a,b)=>a.dataset.name.localeCompare(b.dataset.name)
    :(a,b)=>num(key)(a)-num(key)(b);
  for(const list of [cards,rows]){
    const sorted=[...list].sort(cmp);
    for(const el of sorted){
      const s=parseFloat(el.dataset.speed),ok=s>=lo&&s<=hi&&(beta===''||el.dataset.beta===beta);
      el.classList.toggle('hidden',!ok);el.parentNode.appendChild(el);
    }
  }
}
for(const id of ['sort','smin','smax','beta'])
  document.getElementById(id).addEventListener('input',apply);
function compare(){
  const a=document.getElementById('ca').value,b=document.getElementById('cb').value;
  const box=document.getElementById('compare');
  const va=document.getElementById('va'),vb=document.getElementById('vb');
  if(va.getAttribute('src')!==a)va.src=a;
  if(vb.getAttribute('src')!==b)vb.src=b;
  box.classList.add('on');
  const start=()=>{va.currentTime=0;vb.currentTime=0;return Promise.all([va.play(),vb.play()]);};
  va.ontimeupdate=()=>{if(Math.abs(vb.currentTime-va.currentTime)>0.08)vb.currentTime=va.currentTime;};
  const ready=v=>new Promise(ok=>{const t=()=>v.readyState>=2?ok():setTimeout(t,50);t();});
  return Promise.all([ready(va),ready(vb)]).then(start);
}
document.getElementById('cgo').addEventListener('click',()=>compare());
const errors=[];window.addEventListener('error',e=>errors.push(String(e.message||e)));
const oe=console.error;console.error=(...a)=>{errors.push(a.join(' '));oe(...a);};
const within=(p,ms)=>Promise.race([p,new Promise((_,no)=>setTimeout(()=>no('timeout'),ms))]);
async function selftest(){
  const out={errors,images:[],videos:[],compare:null};
  const imgs=[...document.images];
  await Promise.all(imgs.map(i=>within(i.decode(),5000).catch(()=>{})));
  for(const i of imgs)out.images.push({src:i.getAttribute('src'),width:i.naturalWidth});
  for(const v of document.querySelectorAll('#cards video')){
    const r={src:v.getAttribute('src'),expected:parseFloat(v.dataset.duration)};
    try{
      if(v.error)throw new Error('media error '+v.error.code);
      if(v.readyState<1)await within(new Promise((ok,no)=>{
        v.onloadedmetadata=ok;v.onerror=()=>no(new Error('media error '+v.error.code));}),5000);
      r.duration=v.duration;await within(v.play(),5000);
      const t0=v.currentTime;  // playing: the clock moves (polled: a busy machine decodes late)
      for(let k=0;k<20&&v.currentTime<=t0;k++)await new Promise(ok=>setTimeout(ok,200));
      r.advanced=v.currentTime>t0;
      v.pause();
    }catch(e){r.error=String(e&&e.message||e);}
    out.videos.push(r);
  }
  const opts=document.getElementById('ca').options;
  if(opts.length>1){
    document.getElementById('ca').selectedIndex=0;  // the pair the view was loaded with
    document.getElementById('cb').selectedIndex=1;
    try{await within(compare(),20000);
      const va=document.getElementById('va'),vb=document.getElementById('vb');
      await new Promise(ok=>setTimeout(ok,400));
      out.compare={a:!va.paused&&va.currentTime>0,b:!vb.paused&&vb.currentTime>0};
    }catch(e){out.compare={error:String(e&&e.message||e)};}
  }
  out.table=rows.map(tr=>({name:tr.dataset.name,
    cells:Object.fromEntries([...tr.querySelectorAll('td[data-k]')].map(td=>[td.dataset.k,td.textContent]))}));
  document.getElementById('selftest').textContent=JSON.stringify(out);
}
apply();
if(new URLSearchParams(location.search).has('selftest'))selftest();
"""


def _html(runs: list[dict], summary: dict) -> str:
    e = html.escape
    counts = summary.get("counts") or {}
    title = f"runner_usd batch review: {os.path.basename(str(summary.get('out', '')))}"
    betas = sorted({r["beta"] for r in runs if r["beta"] is not None})
    with_movie = [r for r in runs if "movie" in r["media"]]
    opts = "".join(f'<option value="{e(r["media"]["movie"])}">{e(str(r["name"]))}</option>'
                   for r in with_movie)
    opts_b = "".join(f'<option value="{e(r["media"]["movie"])}"{" selected" if i == 1 else ""}>'
                     f'{e(str(r["name"]))}</option>' for i, r in enumerate(with_movie))
    # the comparison view starts on the first two movies, loaded with the page
    pre = [f' src="{e(r["media"]["movie"])}"' for r in with_movie[:2]]
    pre_a, pre_b = (pre + ["", ""])[0], (pre[1:] + pre[:1] + [""])[0]
    cols = ("eval", "gamma", "effort")
    body_rows = "".join(
        f'<tr data-name="{e(str(r["name"]))}" data-speed="{r["speed"]}" data-beta="{r["beta"]}"'
        f' data-eval="{r["scores"].get("eval", 1)}"><td>{e(str(r["name"]))}</td>'
        f'<td>{e(str(r["status"]))}</td><td data-k="speed">{_num(r["speed"])}</td>'
        f'<td data-k="beta">{_num(r["beta"])}</td>'
        + "".join(f'<td data-k="{k}">{_num(r["scores"].get(k), 6)}</td>' for k in cols)
        + "</tr>" for r in runs)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>
<meta name="viewport" content="width=device-width,initial-scale=1"><style>{_CSS}</style></head>
<body><header><h1>{e(title)}</h1><div>{counts.get("ok", 0)} ok, {counts.get("failed", 0)}
failed of {counts.get("runs", len(runs))} runs · ranges: runner_usd.realism</div></header>
<div class="controls"><label>sort <select id="sort"><option value="name">name</option>
<option value="speed">speed</option><option value="beta">β</option><option value="eval">eval
</option></select></label><label>speed from <input id="smin" type="number" step="0.5" size="4">
</label><label>to <input id="smax" type="number" step="0.5" size="4"></label>
<label>β <select id="beta"><option value="">all</option>{"".join(
        f'<option value="{b}">{_num(b)}</option>' for b in betas)}</select></label>
<label>compare <select id="ca">{opts}</select> with <select id="cb">{opts_b}</select></label>
<button id="cgo">play both</button></div>
<div id="compare"><video id="va" muted loop playsinline preload="auto"{pre_a}></video><video
id="vb" muted loop playsinline preload="auto"{pre_b}></video></div>
<table id="summary"><thead><tr><th>name</th><th>status</th><th>speed (m/s)</th><th>β</th>
<th>eval</th><th>γ</th><th>E_r</th></tr></thead><tbody>{body_rows}</tbody></table>
<main id="cards">{"".join(_card(r) for r in runs)}</main>
<pre id="selftest" hidden></pre><script>{_JS}</script></body></html>
"""
