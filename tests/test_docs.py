"""The documentation keeps its promises: what it names exists, and what it says to type runs.

- The key reference of scenarios/README.md names every key the schema has.
- The README is a front door: at most 200 lines, and its first two code blocks are the two
  commands (the second one is what ``.ci/run`` runs); its three everyday commands run as
  written, and its scenario is the shipped file it says it is.
- Every ``haic-mj ...`` command in the README, docs/*.md and the other READMEs parses, and
  every shipped scenario a ``run`` names validates with its ``--set`` items. A benchmark
  script a document names exists and has the flags it is given.
- LICENSE, CITATION.cff and CHANGELOG.md agree with the package: MIT, its version.
- Every relative link resolves (to a file, and to a heading where it names one), and every
  repository path written in backticks (``haic_mj/stats.py``, ``tests/test_dask.py``,
  ``controllers/haic.py``) exists.
"""

from __future__ import annotations

import contextlib
import io
import re
import shlex
import subprocess
from pathlib import Path

import pytest
import yaml

import haic_mj
from haic_mj.cli import parser
from haic_mj.scenario import frontier, schema, tasks
from tests.conftest import REPO, run_cli

README = REPO / "scenarios" / "README.md"
SECTIONS = {
    "": schema.ScenarioModel,
    "controllers[i]": schema.ControllerEntry,
    "arc": schema.ArcStarts,
    "poses": schema.PoseStarts,
    "random": tasks.RandomStarts,
    "random.around_goal": tasks.AroundGoal,
    "random.box": tasks.Box,
    "sensor": schema.Sensor,
    "stop": schema.Stop,
    "metrics": schema.Metrics,
    "record": schema.Record,
    "report": schema.Report,
    "frontier": frontier.Frontier,
    "frontier.classes.<name>": frontier.FrontierClass,
}


@pytest.mark.parametrize("section", sorted(SECTIONS))
def test_every_schema_key_is_documented(section):
    text = README.read_text()
    missing = [k for k in SECTIONS[section].model_fields if k != "type" and f"`{k}" not in text
               and f"`{section}.{k}`" not in text]  # fmt: skip
    assert not missing, f"scenarios/README.md does not document {section or 'top-level'} {missing}"


# --- the documents and what they contain -----------------------------------------------------
def _tracked_markdown() -> list[Path]:
    """Every Markdown file of the repository: the README, docs/, the other READMEs."""
    names = subprocess.run(["git", "ls-files", "*.md"], cwd=REPO, capture_output=True,
                           text=True, check=True).stdout.split()  # fmt: skip
    untracked_yet = [*REPO.glob("*.md"), *(REPO / "docs").glob("*.md")]
    return sorted({REPO / n for n in names}.union(untracked_yet))


DOCS = _tracked_markdown()
FRONT_DOOR = REPO / "README.md"
SHIPPED = {p.stem for p in haic_mj.SCENARIO_DIR.glob("*.yaml")}
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", flags=re.DOTALL | re.MULTILINE)


def _rel(path: Path) -> str:
    return str(path.relative_to(REPO))


def _prose(text: str) -> str:
    """The text outside fenced code blocks (inline code spans are kept)."""
    return FENCE.sub("", text)


def _code_lines(text: str) -> list[str]:
    """Command lines: fenced code, indented code, and inline code spans; ``\\`` joins lines."""
    lines = [line for _, block in FENCE.findall(text) for line in block.splitlines()]
    prose = _prose(text)
    lines += [line[4:] for line in prose.splitlines() if line.startswith("    ")]
    joined = re.sub(r"\\\n\s*", " ", "\n".join(lines)).splitlines()
    spans = [re.sub(r"\s+", " ", s) for s in re.findall(r"`([^`]+)`", prose)]
    return joined + spans


def _commands(program: str) -> list[tuple[str, list[str]]]:
    """Every command of ``program`` in the docs, as (where, argv), placeholders kept."""
    found = []
    for doc in DOCS:
        for line in _code_lines(doc.read_text()):
            for part in re.split(r"&&|\|\||;|\|(?=\s)", line):
                try:
                    words = shlex.split(part, comments=True)
                except ValueError:  # an unbalanced quote: a fragment of prose, not a command
                    continue
                while words and re.fullmatch(r"[A-Z_]+=\S*", words[0]):
                    words.pop(0)  # PYTHONPATH=. and the like
                if words[:1] == [program]:
                    found.append((_rel(doc), words[1:]))
    return found


HAIC_MJ = [(where, argv) for where, argv in _commands("haic-mj") if argv]
#: What the reader fills in: ``SCENARIO``, ``DIR``, ``<scenario>``, ``params: P``, ``$m``.
TEMPLATE = re.compile(r"^<.*>$|^[A-Z_]+(/|$)|\b[A-Z]\b|\$|HOST")


def test_the_docs_have_commands():
    where = {w for w, _ in HAIC_MJ}
    assert len(HAIC_MJ) >= 40
    assert {"README.md", "docs/scenarios.md", "docs/reproduction.md"} <= where


def _parse(argv: list[str]) -> tuple[object, str]:
    """The parsed arguments (None when parsing stopped) and what argparse printed."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            return parser().parse_args(argv), ""
        except SystemExit as stop:  # --version and --help exit 0; a usage error exits 2
            return None, "" if stop.code == 0 else err.getvalue()


def _unknown_names(argv: list[str]) -> str:
    """What a mention names that haic-mj does not have: its subcommand, then its flags."""
    (commands,) = [a.choices for a in parser()._actions if a.dest == "command"]
    assert isinstance(commands, dict)  # subcommand name -> its parser
    if argv[0] not in commands:
        return f"no subcommand {argv[0]}"
    flags = set(commands[argv[0]]._option_string_actions)
    return " ".join(f"no flag {w}" for w in argv[1:] if w.startswith("-") and w not in flags)


@pytest.mark.parametrize(("where", "argv"), HAIC_MJ, ids=[" ".join(a)[:60] for _, a in HAIC_MJ])
def test_every_documented_command_parses(where, argv):
    """A whole command parses; a mention (``haic-mj init``, ``view --bind``) names real things."""
    argv = [w for w in argv if w != "..."]  # "and so on"
    args, error = _parse(argv)
    if re.search(r"arguments are required|expected one argument", error):  # a mention
        error = _unknown_names(argv)
    assert not error, f"{where}: haic-mj {' '.join(argv)}: {error}"
    if getattr(args, "command", None) == "run" and args.resume is None:
        _check_run(where, args)


def _check_run(where: str, args) -> None:
    """A shipped scenario validates with its --set items; a scenario file exists."""
    name = args.scenario or "thesis_arena"
    if TEMPLATE.search(name) or any(TEMPLATE.search(s) for s in args.overrides):
        return  # a template: the reader fills it in
    if name in SHIPPED:
        haic_mj.load(name, args.overrides)  # raises ScenarioError naming what is wrong
    elif "/" in name:
        assert (REPO / name).is_file(), f"{where}: no scenario file {name}"
    else:  # the reader's own file (my.yaml, mine.yaml)
        assert name.endswith((".yaml", ".yml")), f"{where}: no shipped scenario {name!r}"


PYTHON = _commands("python")


@pytest.mark.parametrize(("where", "argv"), PYTHON, ids=[" ".join(a)[:60] for _, a in PYTHON])
def test_every_documented_script_and_test_file_exists(where, argv):
    """A benchmark has the flags it is given; a test file given to pytest exists."""
    words = [w.strip("[]") for w in argv]
    if words[0].startswith("benchmarks/"):
        script = REPO / words[0]
        assert script.is_file(), f"{where}: no {words[0]}"
        source = script.read_text()
        for flag in (w for w in words[1:] if w.startswith("--")):
            assert f'"{flag}"' in source, f"{where}: {words[0]} has no {flag}"
    for path in (w for w in words if w.startswith("tests/")):
        assert (REPO / path).is_file(), f"{where}: no {path}"


# --- links and paths -------------------------------------------------------------------------
def _slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", r"\1", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(doc: Path) -> set[str]:
    return {_slug(m) for m in re.findall(r"^#+ (.*)$", _prose(doc.read_text()), re.MULTILINE)}


LINKS = [(doc, target) for doc in DOCS
         for target in re.findall(r"\]\(([^)\s]+)\)", _prose(doc.read_text()))
         if not re.match(r"[a-z]+:", target)]  # fmt: skip


@pytest.mark.parametrize(("doc", "target"), LINKS, ids=[f"{_rel(d)}:{t}" for d, t in LINKS])
def test_every_relative_link_resolves(doc, target):
    path, _, anchor = target.partition("#")
    dest = (doc.parent / path).resolve() if path else doc
    assert dest.exists(), f"{_rel(doc)}: link to {target}: no such file"
    if anchor:
        assert anchor in _anchors(dest), f"{_rel(doc)}: link to {target}: no such heading"


#: Where a path in backticks may be relative to, besides its document's folder.
ROOTS = (REPO, REPO / "haic_mj")
FOLDERS = ("haic_mj", "tests", "benchmarks", "models", "scenarios", "examples", "docs",
           "controllers", "plants", "runner", "scenario", "viz", "report", "frontier",
           "disturbances", "sensors")  # fmt: skip
TOP = "(?:" + "|".join(FOLDERS) + ")"
PATHS = sorted({(doc, p) for doc in DOCS
                for p in re.findall(rf"`({TOP}/[\w./-]*)`", _prose(doc.read_text()))})  # fmt: skip


@pytest.mark.parametrize(("doc", "path"), PATHS, ids=[f"{_rel(d)}:{p}" for d, p in PATHS])
def test_every_named_path_exists(doc, path):
    assert any((root / path).exists() for root in (doc.parent, *ROOTS)), f"{_rel(doc)}: no {path}"


# --- the README as a front door ---------------------------------------------------------------
def _blocks(text: str) -> list[tuple[str, str]]:
    return FENCE.findall(text)


def test_the_readme_is_a_front_door():
    text = FRONT_DOOR.read_text()
    assert len(text.splitlines()) <= 200
    first, second = (code.strip() for _, code in _blocks(text)[:2])
    install = 'pip install -e ".[dev]"'
    assert first == f"python3 -m venv .venv && . .venv/bin/activate && {install} && haic-mj run"
    assert second == f'{install} && python -m pytest -q -n auto -m "not slow"'
    assert "A virtual environment is the recommended setup" in text
    assert 'python -m pytest -q -n auto -m "not slow"' in (REPO / ".ci" / "run").read_text()
    for doc in ("reproduction", "performance", "reliability", "scenarios"):
        assert f"(docs/{doc}.md)" in text


def test_the_readme_scenario_is_the_shipped_file():
    blocks = _blocks(FRONT_DOOR.read_text())
    (block,) = [code for lang, code in blocks if lang == "yaml" and code.startswith("# scenarios/")]
    path = REPO / block.splitlines()[0].removeprefix("# ")
    assert yaml.safe_load(block) == yaml.safe_load(path.read_text())


def test_the_readme_everyday_commands_run(tmp_path):
    text = FRONT_DOOR.read_text()
    section = text[text.index("### Three everyday commands") :]
    (_, block), *_ = _blocks(section)
    lines = [shlex.split(line, comments=True) for line in block.strip().splitlines()]
    assert len(lines) == 3 and all(words[0] == "haic-mj" for words in lines)
    outputs = []
    for words in lines:
        res = run_cli(*words[1:], "--workers", "1", cwd=tmp_path) if words[1] == "run" else \
            run_cli(*words[1:], cwd=tmp_path)  # fmt: skip
        assert res.returncode == 0, f"{' '.join(words)}\n{res.stderr}"
        outputs.append(res.stdout)
    assert sorted(line.split()[0] for line in outputs[0].splitlines()) == sorted(SHIPPED)
    assert (tmp_path / "results" / "thesis_noise" / "figures").is_dir()
    assert "haic eps=0.01 sigma_n=0.001" in outputs[2]


# --- license, citation, changelog -------------------------------------------------------------
def test_license_citation_and_changelog_agree_with_the_package():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    with open(REPO / "pyproject.toml", "rb") as f:
        assert tomllib.load(f)["project"]["license"] == "MIT"
    license_ = (REPO / "LICENSE").read_text()
    assert license_.startswith("MIT License\n\nCopyright (c) 2026 the haic-mj authors\n")
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and {"message", "title", "authors"} <= set(cff)
    assert str(cff["version"]) == haic_mj.__version__ and cff["license"] == "MIT"
    (thesis,) = [r for r in cff["references"] if r["type"] == "thesis"]
    title = "Hierarchical Active Inference Control for a nonholonomic mobile robot"
    assert thesis["title"] == title and thesis["year"] == 2023
    assert thesis["authors"] == [{"family-names": "Benist", "given-names": "B.P."}]
    changelog = (REPO / "CHANGELOG.md").read_text()
    versions = re.findall(r"^## \[(\d[^\]]*)\]", changelog, re.MULTILINE)
    assert versions[:1] == [haic_mj.__version__], "the newest release in CHANGELOG.md"
