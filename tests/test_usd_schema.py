"""The codeless RunnerGeneAPI schema: generated files agree with the source and the gene table,
the plugin registers at import, and files stay readable without it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

from runner_usd import genes
from runner_usd.usd import schema

FILES = ("schema.usda", "generatedSchema.usda", "plugInfo.json")


def test_registered_at_import_and_loaded():
    from pxr import Plug, Usd

    assert schema.is_registered()
    assert Plug.Registry().GetPluginWithName(schema.PLUGIN_NAME) is not None
    d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(schema.SCHEMA_NAME)
    assert d is not None
    assert sorted(d.GetPropertyNames()) == sorted(a.name for a in schema.ATTRIBUTES)
    for a in schema.ATTRIBUTES:  # typed, documented (the doc survives in the registry)
        spec = d.GetSchemaAttributeSpec(a.name)
        assert str(spec.typeName) == a.type_name
        assert "unit" in spec.customData["userDocBrief"].lower()


def test_schema_dir_is_absolute_package_data():
    p = schema.schema_dir()
    assert p.is_absolute()
    assert all((p / f).is_file() for f in FILES)


def test_generated_files_agree_with_source(tmp_path):
    schema.generate(tmp_path)
    for f in FILES:
        assert (tmp_path / f).read_bytes() == (schema.schema_dir() / f).read_bytes(), (
            f"schemas/{f} is stale: run python -m runner_usd.usd.schema --write")
    info = json.loads((schema.schema_dir() / "plugInfo.json").read_text().split("\n", 3)[3])
    plug = info["Plugins"][0]
    assert (plug["LibraryPath"], plug["ResourcePath"], plug["Root"]) == ("", ".", ".")
    assert "@" not in json.dumps(info)  # no usdGenSchema placeholders left
    (t,) = plug["Info"]["Types"].values()
    assert t["schemaKind"] == "singleApplyAPI" and t["schemaIdentifier"] == "RunnerGeneAPI"


def test_schema_source_gene_attributes_match_gene_table():
    from pxr import Sdf

    layer = Sdf.Layer.FindOrOpen(str(schema.schema_dir() / "schema.usda"))
    cls = layer.GetPrimAtPath("/RunnerGeneAPI")
    names = [p.name for p in cls.properties if p.name.startswith("runner:gene:")]
    assert names == [f"runner:gene:{g.usd_name}" for g in genes.GENES]
    for g in genes.GENES:
        spec = cls.properties[f"runner:gene:{g.usd_name}"]
        assert str(spec.typeName) == "double"
        assert f"unit: {g.unit}" in spec.documentation
        assert f"[{g.low:g}, {g.high:g}]" in spec.documentation
    others = {p.name for p in cls.properties} - set(names)
    assert others == {a.name for a in schema.ATTRIBUTES if a.group != "gene"}
    assert "runner:eta" not in others and "runner:gene:eta" in names  # η is a gene, once
    assert layer.GetPrimAtPath("/RunnerGeneAPI").customData["apiSchemaType"] == "singleApply"


def test_schema_path_command(cli_run, capsys):
    assert cli_run("schema-path", []) == 0
    assert capsys.readouterr().out.strip() == str(schema.schema_dir())
    assert cli_run("schema-path", ["--json"]) == 0
    assert json.loads(capsys.readouterr().out)["registered"] is True


def _python(code: str, env=None) -> subprocess.CompletedProcess:
    e = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    e.update(env or {})
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env=e, check=False, timeout=120)


def test_readable_without_plugin_and_visible_with_plugin_path(tmp_path, motion):
    from runner_usd.usd.animation import write_animation

    path = write_animation(motion, tmp_path / "run.usda", beta=0.25)
    code = f"""
        from pxr import Usd
        s = Usd.Stage.Open({str(path)!r})
        p = s.GetPrimAtPath('/Runner/Skel/Anim')
        print(p.HasAPI('RunnerGeneAPI'), p.GetAttribute('runner:gene:speed').Get(),
              p.GetAttribute('runner:beta').Get())
    """
    plain = _python(code)  # a studio tool that never loaded the schema
    assert plain.returncode == 0, plain.stderr
    assert plain.stdout.split() == ["False", "5.0", "0.25"]
    withp = _python(code, {"PXR_PLUGINPATH_NAME": str(schema.schema_dir())})  # usdview & co.
    assert withp.returncode == 0, withp.stderr
    assert withp.stdout.split() == ["True", "5.0", "0.25"]


def test_late_registration_is_reported_not_silent():
    # a stage opened before runner_usd.usd is imported freezes the schema registry without us
    r = _python("""
        import warnings
        from pxr import Usd, UsdGeom
        UsdGeom.Xform.Define(Usd.Stage.CreateInMemory(), '/A')  # builds the schema registry
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter('always')
            import runner_usd.usd
        from runner_usd.usd import schema
        print(schema.is_registered(), any('before opening any USD stage' in str(x.message)
                                           for x in w))
        try:
            schema.require()
        except Exception as e:
            print(type(e).__name__)
    """)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "True", "RunnerError"]


def test_values_rejects_unknown_keys():
    from runner_usd.errors import RunnerError

    with pytest.raises(RunnerError, match="unknown scores"):
        schema.values(genes.DEFAULT, scores={"gama": 1.0})


def test_the_runner_usd_entry_point_runs_both_schema_commands(tmp_path, motion, capsys):
    # through the whole command line (every subcommand's parser), not one subcommand's
    from runner_usd.cli import main
    from runner_usd.usd.animation import write_animation

    assert main(["schema-path"]) == 0
    assert capsys.readouterr().out.strip() == str(schema.schema_dir())
    path = write_animation(motion, tmp_path / "run.usda")
    assert main(["validate", str(path)]) == 0
    assert capsys.readouterr().out.strip() == f"{path}: ok"
