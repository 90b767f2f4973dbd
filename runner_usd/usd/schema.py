"""The RunnerGeneAPI schema: attribute table, plugin registration and source generation.

RunnerGeneAPI is a *codeless* single-apply API schema (no compiled code): the plugin is the
folder ``schemas/`` (the installed package ``runner_usd.schemas``) holding ``schema.usda`` (the
source), and ``generatedSchema.usda`` + ``plugInfo.json`` made from it by usd-core's
``usdGenSchema``. All three files are committed; nothing is generated at run time.

``schema.usda`` itself is rendered from :data:`runner_usd.genes.GENES` by :func:`schema_source`
so that the schema can never drift from the gene table (a test regenerates and compares). After
changing the gene table run::

    python -m runner_usd.usd.schema --write

Registration happens when ``runner_usd`` is imported (:func:`register`), because usd-core only
reads codeless schemas that are registered before its schema registry is first built (opening a
stage builds it). Other tools (usdview, Houdini, Omniverse) find the schema through
``PXR_PLUGINPATH_NAME=$(runner-usd schema-path)``. Files stay readable without the plugin: the
values are ordinary attributes.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
from pxr import Plug, Sdf, Usd

from .. import __version__, variant
from .. import genes as _genes
from ..errors import RunnerError
from ..files import atomic_write_bytes

__all__ = [
    "SCHEMA_NAME", "PLUGIN_NAME", "Attr", "ATTRIBUTES", "GENE_ATTRS", "BETA_ATTR", "SCORE_ATTRS",
    "PROVENANCE_ATTRS", "CHARACTER_ATTRS", "schema_dir", "register", "require", "is_registered",
    "schema_source", "generate", "main", "provenance", "values", "character_values", "apply",
]

SCHEMA_NAME = "RunnerGeneAPI"
PLUGIN_NAME = "runnerUsd"


@dataclass(frozen=True)
class Attr:
    """One attribute of RunnerGeneAPI.

    Attributes
    ----------
    key : str
        Python key (gene name, ``beta``, score or provenance key).
    name : str
        USD attribute name, e.g. ``runner:gene:legLength``.
    type_name : str
        Sdf value type name: ``double``, ``bool``, ``int`` or ``string``.
    doc : str
        Documentation, with the unit.
    group : str
        ``gene``, ``beta``, ``score``, ``provenance`` or ``character``.
    """

    key: str
    name: str
    type_name: str
    doc: str
    group: str


def _gene_doc(g: _genes.Gene) -> str:
    return (f"{g.doc} Paper symbol {g.symbol}; unit: {g.unit}; "
            f"allowed [{g.low:g}, {g.high:g}]; default {g.default:g}.")


GENE_ATTRS: tuple[Attr, ...] = tuple(
    Attr(g.name, f"runner:gene:{g.usd_name}", "double", _gene_doc(g), "gene") for g in _genes.GENES
)
BETA_ATTR = Attr(
    "beta", "runner:beta", "double",
    "Emotion parameter beta of eq 16 that the gene was evolved with: 0 is the most economical run, "
    "larger is brisker. Unit: 1 (dimensionless); allowed [0, 1).", "beta")
SCORE_ATTRS: tuple[Attr, ...] = (
    Attr("gamma", "runner:score:gamma", "double",
         "Smoothness disconnect gamma of eq 14 (lower is smoother). Unit: 1 (dimensionless).",
         "score"),
    Attr("effort", "runner:score:effort", "double",
         "Energy consumption rate E_r of eq 14 per metre travelled, scaled to order one: the "
         "angular part plus the metabolic part. Unit: 1 (dimensionless).", "score"),
    Attr("angular", "runner:score:angular", "double",
         "The angular-acceleration part of E_r, eq 14 as printed over the actuated joints. "
         "Unit: 1 (dimensionless).", "score"),
    Attr("metabolic", "runner:score:metabolic", "double",
         "The metabolic part of E_r: bounce, leg swing, cubed muscle stress, support and the "
         "knee's fold "
         "(runner_usd.fitness.metabolic). Unit: 1 (dimensionless).", "score"),
    Attr("eval", "runner:score:eval", "double",
         "Fitness eval of eq 15 (or its beta form, eq 16); lower is better. Unit: 1 "
         "(dimensionless).", "score"),
    Attr("feasible", "runner:score:feasible", "bool",
         "Whether the model ran the gene to a steady cycle (section 4.1). Unit: none (bool).",
         "score"),
)
PROVENANCE_ATTRS: tuple[Attr, ...] = (
    Attr("seed", "runner:provenance:seed", "int",
         "Random seed of the evolution that produced the gene. Unit: none (integer).",
         "provenance"),
    Attr("generation", "runner:provenance:generation", "int",
         "Generation in which the gene was found. Unit: none (integer count).", "provenance"),
    Attr("toolkitVersion", "runner:provenance:toolkitVersion", "string",
         "runner_usd version that wrote the values. Unit: none (version string).", "provenance"),
    Attr("usdVersion", "runner:provenance:usdVersion", "string",
         "usd-core version that wrote the file. Unit: none (version string).", "provenance"),
    Attr("numpyVersion", "runner:provenance:numpyVersion", "string",
         "numpy version used by the model. Unit: none (version string).", "provenance"),
    Attr("spec", "runner:provenance:spec", "string",
         "Name of the run spec (or command) that produced the gene. Unit: none (name).",
         "provenance"),
    Attr("model", "runner:provenance:model", "string",
         "The model that ran the gene (runner_usd.variant): 'natural' (the rolling foot "
         "and the departures that go with it) or 'paper' (the paper's model as printed); "
         "replay runs the same one. Files without it were written by the paper's model. "
         "Unit: none (name).", "provenance"),
)
CHARACTER_ATTRS: tuple[Attr, ...] = (
    Attr("name", "runner:character:name", "string",
         "Name of the body the gene ran on: a preset (adult, child, heavy, tall, long_legs) or "
         "a body file's name. Unit: none (name).", "character"),
    Attr("hash", "runner:character:hash", "string",
         "SHA-256 (first 16 hex digits) of the body without its name: two files ran on the "
         "same body exactly when their hashes are equal. Unit: none (hex digest).", "character"),
    Attr("body", "runner:character:body", "string",
         "The body itself as canonical JSON (runner_usd.character.Character.to_dict: rest "
         "joint positions in metres, height, mass in kg, segment mass fractions, and the "
         "joints' names by role where they are not the roles): what replay runs the gene on. "
         "Unit: none (JSON).", "character"),
)
ATTRIBUTES: tuple[Attr, ...] = (*GENE_ATTRS, BETA_ATTR, *SCORE_ATTRS, *PROVENANCE_ATTRS,
                                *CHARACTER_ATTRS)

_SCHEMA_DOC = (
    "The genes, emotion parameter beta, scores, provenance and body of one runner_usd run "
    "(Kang et al., 'An Efficient Control over Human Running Animation with Extension of Planar "
    "Hopper Model'). Applied on a SkelAnimation that the gene produced, or on the prim of a gene "
    "asset. Every value is an ordinary attribute, readable without this schema.")

_state: dict[str, object] = {"registered": False, "error": None}


def schema_dir() -> Path:
    """Absolute path of the schema plugin folder (for ``PXR_PLUGINPATH_NAME``)."""
    return Path(str(resources.files("runner_usd.schemas"))).resolve()


def register(strict: bool = False) -> bool:
    """Register the codeless schema plugin with usd-core and check that it loaded.

    Called once when ``runner_usd`` is imported. Registration must come before usd-core builds
    its schema registry (i.e. before any stage is opened in this process).

    Parameters
    ----------
    strict : bool
        Raise :class:`RunnerError` instead of warning when the schema did not load.

    Returns
    -------
    bool
        True when ``RunnerGeneAPI`` has a prim definition.
    """
    path = str(schema_dir())  # must be absolute: relative plugin paths are ignored silently
    reg = Plug.Registry()
    new = reg.RegisterPlugins(path)
    plugin = reg.GetPluginWithName(PLUGIN_NAME)
    if plugin is None:
        err = (f"{path}: the RunnerGeneAPI schema plugin did not register "
               "(unreadable plugInfo.json?)")
    elif Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SCHEMA_NAME) is None:
        err = (f"{path}: the RunnerGeneAPI schema has no definition in this process "
               f"({len(new)} plugin(s) newly registered); import runner_usd.usd before opening any "
               "USD stage, or set PXR_PLUGINPATH_NAME to this folder")
    else:
        err = None
    _state.update(registered=err is None, error=err)
    if err:
        if strict:
            raise RunnerError(err)
        warnings.warn(err, RuntimeWarning, stacklevel=2)
    return err is None


def is_registered() -> bool:
    """Whether :func:`register` found the schema's prim definition."""
    return bool(_state["registered"])


def require() -> None:
    """Raise :class:`RunnerError` unless RunnerGeneAPI can be applied in this process."""
    if not _state["registered"]:
        register(strict=True)


def provenance(seed=None, generation=None, spec=None) -> dict:
    """Provenance values: the library versions and the model that runs now
    (:func:`runner_usd.variant.current`), plus seed, generation and spec when known.

    No time stamps or host names: the same inputs give the same bytes.
    """
    out = {"toolkitVersion": __version__,
           "usdVersion": ".".join(str(v) for v in Usd.GetVersion()),
           "numpyVersion": np.__version__, "model": variant.current()}
    if seed is not None:
        out["seed"] = int(seed)
    if generation is not None:
        out["generation"] = int(generation)
    if spec is not None:
        out["spec"] = str(spec)
    return out


_PY = {"double": float, "bool": bool, "int": int, "string": str}


def values(gene, beta=None, scores=None, prov=None, character=None) -> dict[str, object]:
    """RunnerGeneAPI attribute values, ``{usd attribute name: python value}``, sorted by name.

    Parameters
    ----------
    gene : (G,) float64
    beta : float, optional
    scores : mapping, optional
        Any of ``gamma``, ``effort``, ``eval``, ``feasible``.
    prov : mapping, optional
        Any of the provenance keys (see :func:`provenance`).
    character : mapping, optional
        Any of ``name``, ``hash``, ``body`` (see :data:`CHARACTER_ATTRS`).
    """
    g = np.asarray(gene, dtype=np.float64).reshape(_genes.G)
    out: dict[str, object] = {a.name: float(v) for a, v in zip(GENE_ATTRS, g, strict=True)}
    if beta is not None:
        out[BETA_ATTR.name] = float(beta)
    for group, table, src in (("scores", SCORE_ATTRS, scores),
                              ("provenance", PROVENANCE_ATTRS, prov),
                              ("character", CHARACTER_ATTRS, character)):
        given = dict(src or {})
        for a in table:
            if given.get(a.key) is not None:
                out[a.name] = _PY[a.type_name](given.pop(a.key))
        if given:
            raise RunnerError(f"unknown {group} key(s) {sorted(given)}; allowed: "
                              + ", ".join(a.key for a in table))
    return dict(sorted(out.items()))


def character_values(character, with_body: bool = False) -> dict[str, str] | None:
    """The ``character`` mapping of :func:`values` for a :class:`runner_usd.character.Character`
    (None for None): its name and content hash, and with ``with_body`` the body's JSON."""
    if character is None:
        return None
    out = {"name": character.name, "hash": character.content_hash()}
    if with_body:
        out["body"] = character.to_json()
    return out


def apply(prim, vals: dict[str, object]) -> None:
    """Apply RunnerGeneAPI on ``prim`` and author ``vals`` (from :func:`values`) as defaults."""
    require()
    prim.ApplyAPI(SCHEMA_NAME)
    types = {a.name: a.type_name for a in ATTRIBUTES}
    for name, v in vals.items():
        attr = prim.CreateAttribute(name, Sdf.ValueTypeNames.Find(types[name]), custom=False)
        attr.Set(v)


# --- the source, schema.usda -------------------------------------------------------------------

def _usda_string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)


def schema_source() -> str:
    """The text of ``schemas/schema.usda``, rendered from the gene table.

    Attributes have no fallback values: an unauthored gene reads as missing, so that strict
    readers can tell "not set" from "set to the default".
    """
    lines = [
        "#usda 1.0",
        "(",
        '    "RunnerGeneAPI: genes, beta, scores and provenance of a runner_usd run. '
        'Generated by runner_usd.usd.schema from runner_usd.genes.GENES; do not edit by hand."',
        "    subLayers = [",
        "        @usd/schema.usda@",
        "    ]",
        ")",
        "",
        'over "GLOBAL" (',
        "    customData = {",
        f'        string libraryName = "{PLUGIN_NAME}"',
        '        string libraryPath = "."',
        "        bool skipCodeGeneration = true",
        "    }",
        ")",
        "{",
        "}",
        "",
        f'class "{SCHEMA_NAME}" (',
        "    inherits = </APISchemaBase>",
        f"    doc = {_usda_string(_SCHEMA_DOC)}",
        "    customData = {",
        '        token apiSchemaType = "singleApply"',
        f"        string userDocBrief = {_usda_string(_SCHEMA_DOC)}",
        f'        string className = "{SCHEMA_NAME}"',
        "    }",
        ")",
        "{",
    ]
    for a in ATTRIBUTES:
        lines.append(f"    {a.type_name} {a.name} (")
        # usdGenSchema keeps only customData.userDocBrief in generatedSchema.usda (it drops
        # `doc` and would cut it to its first sentence): author the whole doc there too.
        lines.append("        customData = {")
        lines.append(f"            string userDocBrief = {_usda_string(a.doc)}")
        lines.append("        }")
        lines.append(f"        doc = {_usda_string(a.doc)}")
        lines.append("    )")
    lines += ["}", ""]
    return "\n".join(lines)


_PLACEHOLDERS = {
    '"@PLUG_INFO_LIBRARY_PATH@"': '""',
    '"@PLUG_INFO_RESOURCE_PATH@"': '"."',
    '"@PLUG_INFO_ROOT@"': '"."',
}


def generate(out_dir, source: str | None = None) -> list[Path]:
    """Run usd-core's usdGenSchema on the schema source and write the plugin files.

    Runs in a subprocess (usdGenSchema builds its own stages and must not see this process's
    schema registry). Needs ``jinja2``.

    Parameters
    ----------
    out_dir : path
        Folder that receives ``schema.usda``, ``generatedSchema.usda`` and ``plugInfo.json``.
    source : str, optional
        Schema text; default :func:`schema_source`.

    Returns
    -------
    list of Path
        The three files written.
    """
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    src = out / "schema.usda"
    text = source if source is not None else schema_source()
    atomic_write_bytes(src, text.encode("utf-8"))
    tool = Path(Usd.__file__).with_name("usdGenSchema.py")
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run([sys.executable, str(tool), "-q", str(src), tmp], env=env,
                              capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            raise RunnerError(f"usdGenSchema failed on {src}: {proc.stderr.strip()[-500:]}")
        gen = Path(tmp, "generatedSchema.usda").read_text(encoding="utf-8")
        info = Path(tmp, "plugInfo.json").read_text(encoding="utf-8")
    for k, v in _PLACEHOLDERS.items():  # a codeless plugin has no library; resources are here
        info = info.replace(k, v)
    atomic_write_bytes(out / "generatedSchema.usda", gen.encode("utf-8"))
    atomic_write_bytes(out / "plugInfo.json", info.encode("utf-8"))
    return [src, out / "generatedSchema.usda", out / "plugInfo.json"]


def main(argv=None) -> int:
    """``python -m runner_usd.usd.schema [--write | --check]``: regenerate or check schemas/."""
    p = argparse.ArgumentParser(prog="python -m runner_usd.usd.schema",
                                description="Regenerate (--write) or check (--check) the "
                                            "RunnerGeneAPI plugin files in schemas/.")
    p.add_argument("--write", action="store_true", help="rewrite the files in schemas/")
    p.add_argument("--check", action="store_true", help="exit 1 if schemas/ is out of date")
    args = p.parse_args(argv)
    target = schema_dir()
    if args.write:
        for f in generate(target):
            print(f)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        generate(tmp)
        stale = [n for n in ("schema.usda", "generatedSchema.usda", "plugInfo.json")
                 if Path(tmp, n).read_bytes() != (target / n).read_bytes()]
    for n in stale:
        print(f"{target / n}: out of date; run python -m runner_usd.usd.schema --write")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
