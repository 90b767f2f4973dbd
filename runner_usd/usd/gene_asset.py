"""Gene assets: one small, byte-stable ``.usda`` per gene, and a strict reader for them.

A gene asset is the version-controlled record of a run: one prim with RunnerGeneAPI applied
and every gene, β, the scores and the provenance as attributes, written in name order, with no
time stamps or host names, so the same gene gives the same bytes and ``git diff`` shows exactly
which values changed. ``runner-usd replay`` regenerates the animation from it.

The reader trusts nothing: a missing attribute, a wrong type, NaN, a value out of its range
(:func:`runner_usd.genes.check`), β outside [0, 1), α at the eq 8 singularity, a file that is
not USD or is truncated, or one that pulls in other layers (sublayers, references, payloads)
gives one :class:`~runner_usd.errors.InputError` or :class:`~runner_usd.errors.ParameterError`
line naming the file, the prim, the attribute, the value and what is allowed.
"""

from __future__ import annotations

import difflib
import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Sdf, Tf

from .. import genes as _genes
from .. import variant
from ..bodies import from_data
from ..character import Character, default_character
from ..errors import InputError, ParameterError
from ..fitness import check_beta
from . import schema
from . import stage as _stage
from .animation import custom_value

__all__ = ["PRIM", "GeneAsset", "write_gene_asset", "read_gene_asset", "common_body",
           "common_model"]

PRIM = "Gene"  # the asset's root prim (its defaultPrim)
_DOC = ("runner_usd gene asset (RunnerGeneAPI). Regenerate the animation with "
        "`runner-usd replay FILE`; schema: PXR_PLUGINPATH_NAME=$(runner-usd schema-path)")


# Score keys that assets written before the metabolic terms do not have.
PART_KEYS = ("angular", "metabolic")
log = logging.getLogger(__name__)


@dataclass
class GeneAsset:
    """The contents of a gene asset.

    Attributes
    ----------
    gene : (G,) float64
        Values in the order of :data:`runner_usd.genes.GENES`.
    beta : float
        eq 16 β, in [0, 1).
    scores : dict
        Any of ``gamma``, ``effort``, ``angular``, ``metabolic``, ``eval`` (float) and
        ``feasible`` (bool).
    provenance : dict
        Any of ``seed``, ``generation`` (int), ``toolkitVersion``, ``usdVersion``,
        ``numpyVersion``, ``spec``, ``model`` (str; read as ``"paper"`` where a file has none).
    character : runner_usd.character.Character
        The body the gene runs on (the default adult for assets that record none).
    path : str
    prim : str
        Path of the prim holding RunnerGeneAPI.
    """

    gene: np.ndarray
    beta: float = 0.0
    scores: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    character: Character = field(default_factory=default_character)
    path: str = ""
    prim: str = "/" + PRIM

    @property
    def model(self) -> str:
        """The model the gene ran on (:mod:`runner_usd.variant`); replay runs it."""
        return self.provenance.get("model", variant.PAPER)


def write_gene_asset(path, gene, *, beta: float = 0.0, scores=None, provenance=None,
                     extra=None, character=None, force: bool = False) -> Path:
    """Write one gene as a text ``.usda`` gene asset, atomically.

    Parameters
    ----------
    path : path ending in ``.usda``
    gene : (G,) float64
        Checked with :func:`runner_usd.genes.check` first.
    beta : float
    scores : mapping, optional
    provenance : mapping, optional
        ``seed``, ``generation``, ``spec``; library versions are added.
    extra : mapping, optional
        Plain data kept in ``customLayerData["runner"]`` (sorted): e.g. the delivery options
        and gait metrics (see :mod:`runner_usd.usd.delivery`).
    character : runner_usd.character.Character, optional
        The body the gene runs on, recorded inline with its hash (default: the adult).
    force : bool
        Overwrite an existing file.

    Returns
    -------
    Path
    """
    p = _stage.check_output(path, force)
    if p.suffix != ".usda":
        raise ParameterError("output", str(p), "a .usda file (gene assets are text, for git)")
    g = np.asarray(gene, dtype=np.float64).reshape(-1)
    if g.shape != (_genes.G,):
        raise ParameterError("gene", f"{g.size} values", f"{_genes.G} values")
    _genes.check(g[None, :], where=str(p))
    b = check_beta(beta, str(p))
    vals = schema.values(g, b, scores, schema.provenance(**(provenance or {})),
                         schema.character_values(character or default_character(), True))
    for k in ("gamma", "effort", "eval"):
        if scores and scores.get(k) is not None and not math.isfinite(float(scores[k])):
            raise ParameterError(k, scores[k], "a finite number", str(p))
    st, layer = _stage.new_stage()
    layer.documentation = _DOC
    prim = st.DefinePrim("/" + PRIM, "Scope")
    schema.apply(prim, vals)  # values() is sorted by name: a stable, diffable order
    _stage.set_metadata(st, fps=24.0, default_prim=PRIM)
    if extra:
        data = custom_value(dict(extra))
        _check_finite(data, str(p))
        layer.customLayerData = {"runner": data}
    return _stage.export(layer, p, force=force)


def _check_finite(d: dict, where: str, prefix: str = "") -> None:
    for k, v in d.items():
        if isinstance(v, dict):
            _check_finite(v, where, f"{prefix}{k}.")
        elif isinstance(v, float) and not math.isfinite(v):
            raise ParameterError(f"{prefix}{k}", v, "a finite number", where)


def _allowed(a: schema.Attr) -> str:
    if a.group == "gene":
        g = _genes.GENES[_genes.INDEX[a.key]]
        return f"double in [{g.low:g}, {g.high:g}] {g.unit}"
    if a.group == "beta":
        return "double in [0, 1)"
    return a.type_name


def _open_layer(p: Path):
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    try:
        layer = Sdf.Layer.OpenAsAnonymous(str(p))  # fresh read, never a cached layer
    except Tf.ErrorException as e:
        raise InputError(f"{p}: not a readable USD file ({_stage.usd_error_message(e)})") from None
    if layer is None:
        raise InputError(f"{p}: not a readable USD file")
    return layer


def _gene_prim(layer, p: Path):
    """The one prim spec that applies RunnerGeneAPI (the defaultPrim when it does)."""
    found = []

    def visit(path):
        spec = layer.GetObjectAtPath(path)
        if spec is not None and hasattr(spec, "GetInfo") and path.IsPrimPath():
            ops = spec.GetInfo("apiSchemas") if spec.HasInfo("apiSchemas") else None
            if ops is not None and schema.SCHEMA_NAME in (
                    list(ops.explicitItems) + list(ops.prependedItems)
                    + list(ops.appendedItems) + list(ops.addedItems)):
                found.append(spec)

    layer.Traverse(layer.pseudoRoot.path, visit)
    dp = layer.defaultPrim
    first = [s for s in found if s.path.pathString == "/" + dp] if dp else []
    if first:
        return first[0]
    if len(found) != 1:
        where = ", ".join(s.path.pathString for s in found)
        raise InputError(f"{p}: {len(found)} prims apply {schema.SCHEMA_NAME} ({where or 'none'});"
                         " allowed: exactly one")
    return found[0]


_TYPE_OK = {"double": (float,), "bool": (bool,), "int": (int,), "string": (str,)}


def read_gene_asset(path, composed: bool = False) -> GeneAsset:
    """Read and check a gene asset (or the RunnerGeneAPI values of any runner_usd file).

    Parameters
    ----------
    path : path
    composed : bool
        Allow files that refer to other layers (e.g. a looping run) and read the values of the
        composed, flattened stage. Gene assets themselves must be self-contained.

    Returns
    -------
    GeneAsset

    Raises
    ------
    InputError
        Not USD, truncated, other layers referenced, no or several RunnerGeneAPI prims,
        attributes missing, of the wrong type or unknown.
    ParameterError
        A value that is NaN or out of its range, β ∉ [0, 1), α at the singularity.
    """
    p = Path(path)
    layer = _open_layer(p)
    deps = sorted(set(layer.GetCompositionAssetDependencies()))
    if composed and (deps or len(layer.subLayerPaths)):
        layer = _stage.open_stage(p).Flatten()
    elif deps or len(layer.subLayerPaths):
        raise InputError(f"{p}: refers to other layers ({', '.join(deps)}); allowed: a "
                         "self-contained file (no sublayers, references or payloads)")
    spec = _gene_prim(layer, p)
    where = f"{p}: {spec.path.pathString}"
    by_name = {a.name: a for a in schema.ATTRIBUTES}
    values: dict[str, object] = {}
    for name, prop in spec.properties.items():
        if not name.startswith("runner:"):
            continue
        a = by_name.get(name)
        if a is None:
            near = difflib.get_close_matches(name, list(by_name), n=1)
            hint = f" (did you mean {near[0]}?)" if near else ""
            raise InputError(f"{where}.{name}: unknown attribute{hint}; allowed: the "
                             f"{schema.SCHEMA_NAME} attributes (runner-usd schema-path)")
        tname = str(prop.typeName) if hasattr(prop, "typeName") else "relationship"
        if tname != a.type_name:
            raise InputError(f"{where}.{name}: has type {tname}; allowed: {_allowed(a)}")
        v = prop.default if prop.HasDefaultValue() else None
        if v is None or not isinstance(v, _TYPE_OK[a.type_name]):
            if a.group in ("gene", "beta"):
                raise InputError(f"{where}.{name}: no value; allowed: {_allowed(a)}")
            continue
        if a.type_name == "double" and not math.isfinite(v):
            raise ParameterError(f"{spec.path.pathString}.{name}", v, _allowed(a), str(p))
        values[name] = v
    for a in (*schema.GENE_ATTRS, schema.BETA_ATTR):
        if a.name not in values:
            raise InputError(f"{where}.{a.name}: missing; allowed: {_allowed(a)}")
    gene = np.array([values[a.name] for a in schema.GENE_ATTRS], dtype=np.float64)
    try:
        _genes.check(gene[None, :])
    except ParameterError as e:
        a = schema.GENE_ATTRS[_genes.INDEX[e.name]]
        raise ParameterError(f"{spec.path.pathString}.{a.name}", e.value, e.allowed,
                             str(p)) from None
    beta = check_beta(values[schema.BETA_ATTR.name], str(p),
                      f"{spec.path.pathString}.{schema.BETA_ATTR.name}")
    scores = {a.key: values[a.name] for a in schema.SCORE_ATTRS if a.name in values}
    prov = {a.key: values[a.name] for a in schema.PROVENANCE_ATTRS if a.name in values}
    missing = []  # fields an asset written before them lacks: one line for them all
    if "model" in prov:
        variant.check(prov["model"], str(p), f"{spec.path.pathString}.runner:provenance:model")
    else:
        missing.append(("runner:provenance:model", "the model that ran",
                        "it runs on the paper's model"))
        prov["model"] = variant.PAPER
    if "effort" in scores:
        # E_r gained two parts (angular, metabolic); an asset written before has E_r alone
        gone = [a.name for a in schema.SCORE_ATTRS if a.key in PART_KEYS and a.key not in scores]
        if gone:
            missing.append((" and ".join(gone), "E_r's angular and metabolic parts",
                            "its scores read as they are"))
    if missing:
        log.warning("%s: %s.%s missing (written before %s); %s", p, spec.path.pathString,
                    ", ".join(m[0] for m in missing), " and ".join(m[1] for m in missing),
                    "; ".join(m[2] for m in missing))
    body = _read_body(values, f"{p}: {spec.path.pathString}")
    return GeneAsset(gene=gene, beta=beta, scores=scores, provenance=prov, character=body,
                     path=str(p), prim=spec.path.pathString)


def common_body(*assets: GeneAsset) -> Character:
    """The body all ``assets`` ran on; InputError (one line) when two differ."""
    first = assets[0]
    for other in assets[1:]:
        if other.character.content_hash() != first.character.content_hash():
            raise InputError(
                f"{first.path} and {other.path}: different bodies ({first.character.name} "
                f"{first.character.content_hash()}, {other.character.name} "
                f"{other.character.content_hash()}); allowed: gene assets of one body")
    return first.character


def common_model(*assets: GeneAsset) -> str:
    """The model all ``assets`` ran on (:mod:`runner_usd.variant`); InputError (one
    line) when two differ."""
    first = assets[0]
    for other in assets[1:]:
        if other.model != first.model:
            raise InputError(f"{first.path} and {other.path}: different models ({first.model}, "
                             f"{other.model}); allowed: gene assets of one model")
    return first.model


def _read_body(values: dict, where: str) -> Character:
    """The recorded body (checked against its hash); the default adult if none is recorded."""
    names = {a.key: a.name for a in schema.CHARACTER_ATTRS}
    text = values.get(names["body"])
    if text is None:
        if names["hash"] in values:
            raise InputError(f"{where}.{names['body']}: missing (the file records a body hash "
                             "but not the body); allowed: the body as JSON")
        return default_character()
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise InputError(f"{where}.{names['body']}: not JSON ({e.msg}); allowed: the body "
                         "as JSON (Character.to_dict)") from None
    body = from_data(data, f"{where}.{names['body']}")
    want = values.get(names["hash"])
    if want is not None and want != body.content_hash():
        raise InputError(f"{where}.{names['hash']}: {want} does not match the recorded body "
                         f"({body.content_hash()}); allowed: the body's own hash (edit neither "
                         "by hand)")
    return body
