"""Untrusted files: study and robot files are parsed with tomllib, stance files with json;
nothing a user supplies is unpickled or evaluated, and the ledger holds plain values.
"""

from __future__ import annotations

import ast
import io
import json
import pickle
import re
import sqlite3
import tokenize
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reliability_support import FIGURES, fast_fake_trial

from microgait.errors import ConfigError
from microgait.robots.spec import load_robot_toml
from microgait.study.config import load_study, study_from_dict
from microgait.study.executors import SerialExecutor
from microgait.study.ledger import COLUMNS, Ledger, ledger_path
from microgait.study.runner import run_study
from microgait.wrench.stance_file import analyse_stance, load_stance_file

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "microgait"
#: Modules that deserialize or evaluate arbitrary data.
UNSAFE_MODULES = {
    "pickle",
    "cPickle",
    "dill",
    "cloudpickle",
    "marshal",
    "shelve",
    "jsonpickle",
    "yaml",
    "joblib",
}
#: Built-ins that run or import arbitrary code.
UNSAFE_BUILTINS = {"eval", "exec", "compile", "__import__"}
#: (file, function) allowed to unpickle, and why: the Dask executor unpickles the trial
#: function that this driver pickled itself, inside the cluster (Dask pickles every task
#: anyway); no user file ever reaches it.
UNPICKLE_ALLOWED = {("study/dask_executor.py", "_probe")}
#: The brief's grep, on code only (comments and strings removed, tokens space-separated).
GREP = re.compile(
    r"\b(pickle \. load|eval \(|exec \(|yaml \. load|marshal \. load|"
    r"shelve \. open|dill \. load)"
)


def _sources() -> list[Path]:
    files = sorted(PACKAGE.rglob("*.py"))
    assert len(files) > 40, files  # the whole package, not an empty glob
    return files


def _code_only(path: Path) -> str:
    """The file's tokens, space-separated, without comments and string literals."""
    tokens = tokenize.generate_tokens(io.StringIO(path.read_text(encoding="utf-8")).readline)
    return " ".join(t.string for t in tokens if t.type not in (tokenize.COMMENT, tokenize.STRING))


def _unsafe_calls(tree: ast.AST) -> list[tuple[str, int, str]]:
    """(enclosing function, line, call) of every unsafe call in a module."""
    found: list[tuple[str, int, str]] = []

    def visit(node: ast.AST, function: str) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            function = node.name
        if isinstance(node, ast.Call):
            func = node.func
            if isinstance(func, ast.Name) and func.id in UNSAFE_BUILTINS:
                found.append((function, node.lineno, f"{func.id}()"))
            if isinstance(func, ast.Attribute) and isinstance(func.value, ast.Name):
                owner, attr = func.value.id, func.attr
                if owner in UNSAFE_MODULES and attr.startswith(
                    ("load", "Unpickler", "open", "unsafe", "full_load")
                ):
                    found.append((function, node.lineno, f"{owner}.{attr}()"))
                if (
                    owner in ("np", "numpy")
                    and attr == "load"
                    and any(k.arg == "allow_pickle" for k in node.keywords)
                ):
                    found.append((function, node.lineno, "numpy.load(allow_pickle=...)"))
        for child in ast.iter_child_nodes(node):
            visit(child, function)

    visit(tree, "<module>")
    return found


def test_no_unpickling_or_eval_in_the_code_base() -> None:
    sources = _sources()
    unexpected = []
    for path in sources:
        rel = path.relative_to(PACKAGE).as_posix()
        allowed = {function for file, function in UNPICKLE_ALLOWED if file == rel}
        for function, line, call in _unsafe_calls(ast.parse(path.read_text(encoding="utf-8"))):
            if not (function in allowed and call.startswith("pickle.load")):
                unexpected.append(f"{rel}:{line} in {function}: {call}")
        for match in GREP.finditer(_code_only(path)):
            if not (allowed and match.group(1) == "pickle . load"):
                unexpected.append(f"{rel}: {match.group(1)}")
    assert not unexpected, unexpected
    FIGURES["untrusted: source files scanned"] += len(sources)


def test_the_scanner_finds_what_it_looks_for(tmp_path: Path) -> None:
    source = tmp_path / "bad.py"
    source.write_text(
        "import pickle, yaml\n"
        "def f(x):\n    return pickle.loads(x), yaml.load(x), eval(x)\n"
        "def retrieval(x):\n    return x  # pickle.load( in a comment is fine\n"
    )
    calls = {call for _, _, call in _unsafe_calls(ast.parse(source.read_text()))}
    assert calls == {"pickle.loads()", "yaml.load()", "eval()"}
    assert [m.group(1) for m in GREP.finditer(_code_only(source))] == [
        "pickle . load",
        "yaml . load",
        "eval (",
    ]


def test_config_loaders_use_the_safe_parsers() -> None:
    for file, parser in (
        ("study/config.py", "parse_toml"),
        ("robots/config_file.py", "tomllib.loads"),
        ("wrench/stance_file.py", "json.loads"),
    ):
        assert parser in _code_only(PACKAGE / file).replace(" ", ""), file


class _Marker:
    """Unpickling this object creates a file: proof that something was unpickled."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


@pytest.mark.parametrize("kind", ["study", "robot", "stance"])
def test_pickled_or_code_payloads_are_rejected_not_run(tmp_path: Path, kind: str) -> None:
    marker = tmp_path / "was-executed"
    payloads = {
        "pickle": pickle.dumps(_Marker(marker)),
        "python": f"__import__('pathlib').Path({str(marker)!r}).touch()\n".encode(),
    }
    loaders = {"study": load_study, "robot": load_robot_toml, "stance": load_stance_file}
    for name, payload in payloads.items():
        path = tmp_path / f"{name}.{'json' if kind == 'stance' else 'toml'}"
        path.write_bytes(payload)
        with pytest.raises(ConfigError):
            loaders[kind](path)
        FIGURES["untrusted: hostile files"] += 1
    # code as a *value* stays a string: never evaluated
    code = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    with pytest.raises(ConfigError):
        if kind == "study":
            study_from_dict({"study": {"robots": [code]}})
        elif kind == "robot":
            load_robot_toml(_write(tmp_path / "r.toml", f"name = {json.dumps(code)}\n"))
        else:
            analyse_stance({"contacts": code})
    FIGURES["untrusted: hostile files"] += 1
    assert not marker.exists()


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def numpy_typed_trial(job: dict[str, Any]) -> dict[str, Any]:
    """A fake trial whose numbers are numpy scalars and arrays (the ledger makes them plain)."""
    result = fast_fake_trial(job)
    result["sim_steps"] = np.int64(result["sim_steps"])
    result["distance_m"] = np.float64(result["distance_m"])
    result["success"] = bool(result["success"])
    result["metrics"] = {
        k: (np.float32(v) if v is not None else np.nan) for k, v in result["metrics"].items()
    }
    result["series"] = np.arange(3.0)
    return result


def object_trial(job: dict[str, Any]) -> dict[str, Any]:
    """A trial returning a non-plain value: recorded as an error, never pickled."""
    return {**fast_fake_trial(job), "extra": _Marker(Path("never-written"))}


def _strict_json(text: str) -> Any:
    def no_constant(name: str) -> None:
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=no_constant)


@pytest.mark.parametrize("trial_fn", [fast_fake_trial, numpy_typed_trial, object_trial])
def test_ledger_holds_plain_values(tmp_path: Path, monkeypatch, trial_fn) -> None:
    monkeypatch.setenv("MICROGAIT_RELIABILITY_FAKE_SLEEP_S", "0")
    monkeypatch.chdir(tmp_path)
    study = study_from_dict(
        {
            "study": {"courses": "0:5", "robots": ["ypp"]},
            "conditions": {"baseline": {}, "amble": {"swing_order": "amble"}},
        }
    )
    run_study(
        study, tmp_path, executor=SerialExecutor(), trial_fn=trial_fn, progress=False, report=False
    )
    conn = sqlite3.connect(ledger_path(tmp_path))
    try:
        declared = {row[1]: row[2] for row in conn.execute("PRAGMA table_info(trials)")}
        assert declared == {name: kind.split()[0] for name, kind in COLUMNS.items()}
        for column in COLUMNS:
            kinds = {r[0] for r in conn.execute(f"SELECT DISTINCT typeof({column}) FROM trials")}
            assert kinds <= {"text", "integer", "real", "null"}, (column, kinds)  # no blobs
        rows = conn.execute("SELECT success, sim_steps, result_json FROM trials").fetchall()
    finally:
        conn.close()
    assert len(rows) == 10
    for success, sim_steps, text in rows:
        result = _strict_json(text)
        assert result["success"] == bool(success)
        if trial_fn is object_trial:
            assert (result["failure_reason"], sim_steps) == ("error", None)
            assert "not plain data" in result["failure_detail"]
        else:
            assert result["sim_steps"] == sim_steps and isinstance(sim_steps, int)
    with Ledger(ledger_path(tmp_path), readonly=True) as ledger:
        for result in ledger.results():
            assert json.loads(json.dumps(result, allow_nan=False)) == result
    assert not Path("never-written").exists()
    FIGURES["untrusted: ledger rows checked"] += len(rows)
