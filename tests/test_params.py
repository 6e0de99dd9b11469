"""Parameter files against their notebooks: every run resolves under every profile, bad files are refused
with the key, the value and the file named."""

from __future__ import annotations

import nbformat
import pytest
import yaml

from sarl_lib import paths, thesis
from sarl_lib.runs import params, rules

RUNS = params.runs()
PROFILES = params.profiles()


def test_the_chapters_and_profiles_exist():
    stems = {r.stem for r in RUNS}
    assert {"ch1_introduction", "ch2_policy_learning"} <= stems
    assert {"full", "quick"} <= set(PROFILES)


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize("run", RUNS, ids=lambda r: r.stem)
def test_every_run_matches_its_notebook(run, profile):
    assert run.notebook_path.exists(), f"{run.params_file} has no notebook {run.notebook_path}"
    values = params.resolve(run.params_file, profile)
    assert set(values) == set(params.notebook_parameters(run.notebook_path))
    assert values["profile"] == profile


@pytest.mark.parametrize("run", RUNS, ids=lambda r: r.stem)
def test_full_profile_is_the_full_block(run):
    full = params.load_yaml(run.params_file)["full"]
    resolved = params.resolve(run.params_file, "full")
    assert {k: resolved[k] for k in full} == full


@pytest.mark.parametrize("profile", PROFILES)
def test_every_profile_key_is_used_by_some_run(profile):
    """A profile is applied only to the runs that have a key, so a misspelt key would silently do nothing."""
    keys = set(params.load_yaml(paths.PARAMS / "profiles" / f"{profile}.yaml"))
    used = set().union(*(params.load_yaml(r.params_file)["full"] for r in RUNS))
    assert keys <= used, f"params/profiles/{profile}.yaml: keys no run has: {sorted(keys - used)}"


def test_quick_profile_is_smaller():
    ch2 = next(r for r in RUNS if r.stem == "ch2_policy_learning")
    full, quick = params.resolve(ch2.params_file, "full"), params.resolve(ch2.params_file, "quick")
    assert full["n_trials"] == 20 and quick["n_trials"] < full["n_trials"]
    assert quick["n_updates"] <= full["n_updates"]


def test_notebook_parameter_cells_hold_literals_only():
    for run in RUNS:
        defaults = params.notebook_parameters(run.notebook_path)
        assert defaults, run.notebook_path


# -- refusals, on a small notebook and parameter tree of their own ------------------------------------------
@pytest.fixture
def tree(tmp_path):
    """params/ with one run ``demo`` and profiles full/quick, and the notebook it feeds."""
    nb = nbformat.v4.new_notebook(
        metadata={"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
    )
    cell = nbformat.v4.new_code_cell(
        'profile = "full"\nn_trials = 20\nn_updates = 49\ntask = "viapoint"\nw_plane = 3.0\nflag = False'
    )
    cell.metadata["tags"] = ["parameters"]
    nb.cells = [cell, nbformat.v4.new_code_cell("print(n_trials)")]
    notebook = tmp_path / "demo.ipynb"
    nbformat.write(nb, notebook)
    root = tmp_path / "params"
    (root / "profiles").mkdir(parents=True)
    (root / "profiles" / "full.yaml").write_text("")
    (root / "profiles" / "quick.yaml").write_text("n_trials: 2\nn_updates: 5\nn_jobs: 1\n")
    full = {"n_trials": 20, "n_updates": 49, "task": "viapoint", "w_plane": 3.0, "flag": False}

    def write(data):
        path = root / "demo.yaml"
        path.write_text(yaml.safe_dump(data))
        return path

    def resolve(data, profile="full"):
        return params.resolve(write(data), profile, notebook=notebook, params_dir=root)

    return {"full": full, "resolve": resolve, "notebook": notebook}


def test_resolves_with_profile_and_own_block(tree):
    full = tree["full"]
    assert tree["resolve"]({"full": full}) == {"profile": "full", **full}
    quick = tree["resolve"]({"full": full, "quick": {"n_updates": 7}}, "quick")
    assert (quick["n_trials"], quick["n_updates"], quick["profile"]) == (2, 7, "quick")
    assert "n_jobs" not in quick  # a profile key the run does not have is skipped
    assert isinstance(tree["resolve"]({"full": {**full, "w_plane": 3}})["w_plane"], float)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda f: {**f, "n_trails": 3}, r"demo\.yaml: unknown key 'n_trails'"),
        (lambda f: {k: v for k, v in f.items() if k != "w_plane"}, r"demo\.yaml: missing key 'w_plane'"),
        (lambda f: {**f, "n_trials": -1}, r"demo\.yaml: n_trials = -1 must be an integer in \[1, 10000\]"),
        (lambda f: {**f, "n_trials": 2.5}, r"demo\.yaml: n_trials = 2\.5 has type float"),
        (lambda f: {**f, "n_trials": True}, r"demo\.yaml: n_trials = True has type bool"),
        (
            lambda f: {**f, "task": "viaplane"},
            r"demo\.yaml: task = 'viaplane' must be one of 'viapoint', 'viapoint_viaplane'",
        ),
        (lambda f: {**f, "w_plane": "three"}, r"demo\.yaml: w_plane = 'three' has type str"),
        (
            lambda f: {**f, "w_plane": -3.0},
            r"demo\.yaml: w_plane = -3\.0 must be a finite number in \[0, 1000\]",
        ),
        (lambda f: {**f, "flag": 1}, r"demo\.yaml: flag = 1 has type int"),
        (lambda f: {**f, "profile": "quick"}, r"demo\.yaml: key 'profile' is set by the resolver"),
    ],
)
def test_bad_files_are_refused_naming_key_value_and_file(tree, change, message):
    with pytest.raises(params.ParamsError, match=message):
        tree["resolve"]({"full": change(dict(tree["full"]))})


def test_bad_structure_is_refused(tree):
    full = tree["full"]
    with pytest.raises(params.ParamsError, match=r"demo\.yaml: missing the 'full' block"):
        tree["resolve"]({"quick": {"n_trials": 2}})
    with pytest.raises(params.ParamsError, match=r"demo\.yaml: unknown top-level key 'fast'"):
        tree["resolve"]({"full": full, "fast": {}})
    with pytest.raises(params.ParamsError, match=r"demo\.yaml \(block 'quick'\): unknown key 'n_trails'"):
        tree["resolve"]({"full": full, "quick": {"n_trails": 2}}, "quick")
    with pytest.raises(params.ParamsError, match=r"unknown profile 'huge'; profiles: full, quick"):
        tree["resolve"]({"full": full}, "huge")


def test_notebook_side_problems_are_refused(tmp_path):
    def notebook(src):
        nb = nbformat.v4.new_notebook(
            metadata={"kernelspec": {"name": "python3", "display_name": "P", "language": "python"}}
        )
        cell = nbformat.v4.new_code_cell(src)
        cell.metadata["tags"] = ["parameters"]
        nb.cells = [cell]
        path = tmp_path / "nb.ipynb"
        nbformat.write(nb, path)
        return path

    with pytest.raises(params.ParamsError, match=r"parameter 'n' = 2 \* 10 is not a literal"):
        params.notebook_parameters(notebook("n = 2 * 10"))
    with pytest.raises(params.ParamsError, match=r"line 2 of the parameters cell has more than one '='"):
        params.notebook_parameters(notebook('a = 1\nb = ""  # "" = empty'))


def test_the_cli_fails_with_the_message(tmp_path, capsys):
    bad = paths.PARAMS / "ch2_policy_learning.yaml"
    code = params.main(["resolve", str(bad), "--profile", "nope", "--output", str(tmp_path / "x.yaml")])
    assert code == 2 and "unknown profile 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "x.yaml").exists()


def test_write_resolved_rewrites_only_on_change(tmp_path):
    run = next(r for r in RUNS if r.stem == "ch2_policy_learning")
    out = tmp_path / "ch2.yaml"
    assert params.write_resolved(run.params_file, "quick", out)
    assert yaml.safe_load(out.read_text())["profile"] == "quick"
    assert not params.write_resolved(run.params_file, "quick", out)
    assert params.write_resolved(run.params_file, "full", out)


def test_current_checks_the_kernel_namespace():
    ns = {"profile": "full", "master_seed": 1, "n_trials": 5, "n_updates": 49, "n_jobs": -1}
    assert params.current("ch1_introduction", ns) == ns
    with pytest.raises(
        params.ParamsError, match=r"n_jobs = 0 must be -1 \(all cores\) or an integer in \[1, 1024\]"
    ):
        params.current("ch1_introduction", {**ns, "n_jobs": 0})
    with pytest.raises(params.ParamsError, match=r"parameter 'n_trials' is not defined"):
        params.current("ch1_introduction", {k: v for k, v in ns.items() if k != "n_trials"})


def test_thesis_values_cover_the_baseline_columns():
    t62, t64 = params.thesis_values("table-6-2"), params.thesis_values("table-6-4")
    assert t62["columns"]["pibb"]["viapoint_distance_mean"] == 7.5e-4
    assert t64["columns"]["pibb"]["viaplane_sse_mean"] == 1.70e-4
    with pytest.raises(params.ParamsError, match="no table 'table-9-9'"):
        params.thesis_values("table-9-9")


# -- the checker is complete (issue: 21 of 43 malformed files passed) --------------------------------------
def test_every_notebook_parameter_has_a_rule():
    """Every non-boolean parameter of every notebook has a type and a range rule."""
    from sarl_lib.runs import rules

    for nb in sorted(paths.NOTEBOOKS.glob("*.ipynb")):
        for key, default in params.notebook_parameters(nb).items():
            assert isinstance(default, bool) or key in rules.RULES, f"{nb.name}: {key} has no rule"
            assert rules.problem(key, default, default) is None, (
                f"{nb.name}: default {key} = {default!r} refused"
            )


@pytest.mark.parametrize(
    "key, value",
    [
        ("n_trials", 10**12),
        ("n_jobs", 10**6),
        ("n_trials", 0),
        ("n_updates", float("inf")),
        ("w_plane", float("inf")),
        ("w_plane", float("nan")),
        ("w_plane", -5.0),
        ("task", "bogus"),
        ("scheduler", "not an address"),
        ("scheduler", "tcp://host:99999"),
        ("master_seed", -1),
    ],
)
def test_out_of_range_values_are_refused(tree, key, value):
    full = {**tree["full"], key: value} if key in tree["full"] else None
    if full is None:  # keys the demo notebook lacks: checked against the rule directly
        from sarl_lib.runs import rules

        assert rules.problem(key, value, value) is not None
        return
    with pytest.raises(params.ParamsError, match=rf"demo\.yaml: {key} = "):
        tree["resolve"]({"full": full})


def test_a_bad_full_value_is_refused_even_when_a_profile_hides_it(tree):
    with pytest.raises(params.ParamsError, match=r"demo\.yaml: n_trials = 0 must be"):
        tree["resolve"]({"full": {**tree["full"], "n_trials": 0}}, "quick")  # quick sets n_trials: 2


def test_a_misspelt_profile_key_is_refused(tree, tmp_path):
    (tmp_path / "params" / "profiles" / "quick.yaml").write_text("n_trails: 2\n")
    with pytest.raises(params.ParamsError, match=r"quick\.yaml: unknown key 'n_trails'"):
        tree["resolve"]({"full": tree["full"]}, "quick")


def test_duplicate_keys_and_non_utf8_files_are_refused_by_name(tree, tmp_path):
    path = tmp_path / "params" / "demo.yaml"
    tree["resolve"]({"full": tree["full"]})
    path.write_text("full:\n  n_trials: 20\n  n_trials: 3\n")
    with pytest.raises(params.ParamsError, match=r"demo\.yaml: not valid YAML: .*duplicate key 'n_trials'"):
        params.load_yaml(path)
    path.write_bytes(b"full:\n  task: vi\xe0point\n")
    with pytest.raises(params.ParamsError, match=r"demo\.yaml: not UTF-8"):
        params.load_yaml(path)


@pytest.mark.parametrize(
    "reply, message", [(None, "nothing answers"), (b"\xff" * 64, "(not a|no) dask scheduler")]
)
def test_an_unreachable_or_foreign_scheduler_stops_naming_key_and_file(reply, message, tcp_endpoint):
    run = next(r for r in RUNS if r.stem == "ch2_policy_learning")
    port = tcp_endpoint(reply)
    values = {**params.resolve(run.params_file, "tiny"), "scheduler": f"tcp://127.0.0.1:{port}"}
    with pytest.raises(
        params.ParamsError,
        match=rf"ch2_policy_learning\.yaml: scheduler = 'tcp://127\.0\.0\.1:{port}': {message}",
    ):
        params.check_schedulers({run: values}, timeout=3.0)


# -- the thesis's data files ---------------------------------------------------------------------------------
def test_the_catalogue_covers_the_chapter_6_runs_and_agrees_with_them():
    from sarl_lib import thesis

    ch6 = {r.name: params.resolve(r.params_file, "full") for r in RUNS if r.notebook == "ch6_experiments"}
    assert set(ch6) == set(thesis.SECTIONS)
    for name, values in ch6.items():
        sec = thesis.SECTIONS[name]
        assert values["experiment"] == name
        for key in ("task", "variance_features"):  # when a run still names them, they are the catalogue's
            assert values.get(key, getattr(sec, key)) == getattr(sec, key)
        assert values.get("use_sessions", sec.human) is sec.human
    assert [s.table for s in thesis.SECTIONS.values()] == [f"table-6-{n}" for n in range(2, 8)]


def test_the_rating_window_uses_the_catalogue_of_thesis_yaml():
    import dataclasses

    from sarl_lib import thesis
    from sarl_lib.rating import sessions

    assert [dataclasses.asdict(v) for v in sessions.MANUAL_PROTOCOLS.values()] == [
        dataclasses.asdict(v) for v in thesis.MANUAL_PROTOCOLS.values()
    ]


def test_thesis_yaml_is_checked_field_by_field(tmp_path):
    from sarl_lib import thesis

    text = (paths.PARAMS / "thesis.yaml").read_text()
    (tmp_path / "thesis.yaml").write_text(text.replace("    first_figure: 3\n", "", 1))
    with pytest.raises(
        thesis.DataFileError,
        match=r"thesis\.yaml: experiments\.viapoint_computer must have "
        r"exactly the fields .*missing \['first_figure'\]",
    ):
        thesis.sections(tmp_path)


# -- numbers as written (issue 22: YAML 1.1 read `1:30` as 90 and `0x10` as 16 without a word) ---------------
def _write_full(tmp_path, n_trials: str, w_plane: str = "3.0"):
    path = tmp_path / "params" / "demo.yaml"
    lines = [f"n_trials: {n_trials}", "n_updates: 49", "task: viapoint", f"w_plane: {w_plane}", "flag: false"]
    path.write_text("full:\n" + "".join(f"  {line}\n" for line in lines))
    return path


@pytest.mark.parametrize(
    "written, readings",
    [
        ("1:30", "YAML 1.1 (PyYAML) reads it as 90, YAML 1.2 as text"),
        ("0x10", "YAML 1.1 (PyYAML) reads it as 16, YAML 1.2 as 16"),
        ("1_000", "YAML 1.1 (PyYAML) reads it as 1000, YAML 1.2 as text"),
        ("0o17", "YAML 1.1 (PyYAML) reads it as the text '0o17', YAML 1.2 as 15"),
        ("+5", "YAML 1.1 (PyYAML) reads it as 5, YAML 1.2 as 5"),
        ("010", "YAML 1.1 (PyYAML) reads it as 8, YAML 1.2 as 10"),
        ("20.", "YAML 1.1 (PyYAML) reads it as 20.0, YAML 1.2 as 20.0"),
    ],
)
def test_numbers_not_written_as_plain_decimals_are_refused_naming_key_value_and_file(
    tree, tmp_path, written, readings
):
    path = _write_full(tmp_path, written)
    with pytest.raises(params.ParamsError) as caught:
        params.resolve(path, "full", notebook=tree["notebook"], params_dir=tmp_path / "params")
    assert str(caught.value) == (
        f"{paths.relative(path)} line 2: full.n_trials = {written} is not a plain decimal number "
        f"({readings}); "
        f'write an integer as 20 or -1, a real as 0.5 or 1.5e-3, or quote a text ("{written}")'
    )


def test_a_real_for_an_integer_key_is_refused_naming_key_value_and_file(tree, tmp_path):
    path = _write_full(tmp_path, "1.0")
    with pytest.raises(
        params.ParamsError,
        match=r"demo\.yaml: n_trials = 1\.0 has type float; the notebook expects int \(default 20\); "
        r"write an integer as a plain decimal \(20, -1\)",
    ):
        params.resolve(path, "full", notebook=tree["notebook"], params_dir=tmp_path / "params")


@pytest.mark.parametrize("written, value", [("1.5e-3", 1.5e-3), ("1e-3", 1e-3), ("2", 2.0), ("0.25", 0.25)])
def test_reals_are_read_in_decimal_and_scientific_notation(tree, tmp_path, written, value):
    path = _write_full(tmp_path, "20", w_plane=written)
    resolved = params.resolve(path, "full", notebook=tree["notebook"], params_dir=tmp_path / "params")
    assert resolved["w_plane"] == value and type(resolved["w_plane"]) is float


def test_an_odd_number_in_a_profile_or_a_list_names_its_file_and_place(tree, tmp_path):
    (tmp_path / "params" / "profiles" / "quick.yaml").write_text("n_trials: 0x2\n")
    with pytest.raises(params.ParamsError, match=r"quick\.yaml line 1: n_trials = 0x2 is not a plain"):
        tree["resolve"]({"full": tree["full"]}, "quick")
    data = tmp_path / "data.yaml"
    data.write_text("table:\n  rows: [1, 2, 1_0]\n")
    with pytest.raises(params.ParamsError, match=r"data\.yaml line 2: table\.rows\[2\] = 1_0 is not a plain"):
        params.load_yaml(data)


@pytest.mark.parametrize("path", sorted(paths.PARAMS.rglob("*.yaml")), ids=lambda p: p.name)
def test_the_committed_files_read_as_yaml_1_1_reads_them(path):
    """The strict reader changes no value of a committed file: each is what PyYAML's safe_load reads."""

    def typed(v):
        if isinstance(v, dict):
            return {k: typed(x) for k, x in v.items()}
        if isinstance(v, list):
            return [typed(x) for x in v]
        return (type(v).__name__, v)

    assert typed(params.load_yaml(path)) == typed(yaml.safe_load(path.read_text()) or {})


@pytest.mark.parametrize("text", ["1e3", "0o17", "1:30", "+5", "010", "1_000", "20", "-1", "yes", "6-3-1"])
def test_the_resolved_files_keep_texts_that_look_like_numbers(tmp_path, text):
    out = tmp_path / "x.yaml"
    values = {"session": text, "n": 5, "x": 1e-05, "inf": float("inf"), "flag": True, "none": None}
    out.write_text(thesis.dump_yaml(values))
    assert params.load_yaml(out) == values


# -- names that end in a newline (issue 22: `$` matches before a final newline) ------------------------------
@pytest.mark.parametrize(
    "value", ["bob\n", "bob\n.jsonl", "a/b", "../x", "..", "a b", ".hidden", "x" * 65, "ok\nmore"]
)
def test_a_session_parameter_that_is_no_plain_name_is_refused(value):
    assert rules.problem("session", value, "") is not None
    assert rules.problem("session", "bob", "") is None and rules.problem("session", "", "") is None


def test_a_scheduler_address_ending_in_a_newline_is_refused():
    assert rules.problem("scheduler", "tcp://host:8786", "") is None
    assert rules.problem("scheduler", "tcp://host:8786\n", "") is not None
    assert rules.probe_scheduler("tcp://127.0.0.1:8786\n", timeout=0.1) == "not an address"
