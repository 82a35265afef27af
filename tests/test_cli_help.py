"""Every ``hri-sim`` command explains itself: ``--help`` has a description and worked examples, and
every example is a command line the parser accepts (the tag ones also run)."""
import argparse
import json
import re
import shlex
from pathlib import Path

import pytest

from hri_sim.cli import build_parser, main

REPO = Path(__file__).resolve().parents[1]


def _commands(parser, path=()):
    """``(path, parser)`` of the parser and of every sub-command under it."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _commands(sub, (*path, name))


COMMANDS = list(_commands(build_parser()))


def _examples(parser) -> list[str]:
    epilog = parser.epilog or ""
    assert "examples:" in epilog, f"no examples in the help of {parser.prog!r}"
    lines = epilog.split("examples:", 1)[1].splitlines()
    return [ln.strip() for ln in lines if ln.strip().startswith("hri-sim ")]


def test_every_command_is_covered():
    names = {" ".join(p) for p, _ in COMMANDS}
    assert {"", "tag", "tag render", "tag print", "tag decode", "render", "run", "demo", "train", "eval",
            "bench"} <= names


@pytest.mark.parametrize("path,parser", COMMANDS, ids=[" ".join(p) or "hri-sim" for p, _ in COMMANDS])
def test_help_has_a_description_and_examples_that_parse(path, parser):
    text = parser.format_help()
    assert parser.description and len(parser.description.split()) >= 8, text
    assert "``" not in text, "reStructuredText markup in the help"
    examples = _examples(parser)
    assert examples, text
    for ex in examples:
        argv = shlex.split(ex, comments=True)[1:]
        assert tuple(argv[:len(path)]) == path or not path, f"{ex!r} is not an example of {' '.join(path)!r}"
        args = build_parser().parse_args(argv)  # SystemExit (status 2) on anything the parser refuses
        assert callable(args.func)
        # Shipped files the examples name exist.
        for word in argv:
            if word.startswith(("envs/", "policies/")):
                assert (REPO / word).is_file(), f"{ex!r} names {word}, which is not shipped"


def test_print_help_lists_every_page_size():
    from hri_sim.tags.printing import PAGE_SIZES_MM

    (_, p), = [(path, p) for path, p in COMMANDS if path == ("tag", "print")]
    text = " ".join(p.format_help().split())
    assert all(size in text for size in PAGE_SIZES_MM), text


def test_the_tag_examples_run(tmp_path, monkeypatch, capsys):
    """The examples of ``hri-sim tag``, ``tag render`` and ``tag print`` run: they render tags,
    print a sheet and a deck, and the tag they render decodes."""
    monkeypatch.chdir(tmp_path)
    for want in (("tag",), ("tag", "render"), ("tag", "print")):
        (parser,) = [p for path, p in COMMANDS if path == want]
        for ex in _examples(parser):
            assert main(shlex.split(ex, comments=True)[1:]) == 0, ex
    assert Path("sheet.pdf").read_bytes().startswith(b"%PDF")
    assert b"<svg" in Path("deck.svg").read_bytes()[:500]
    capsys.readouterr()
    assert main(["tag", "decode", "tag173.png", "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)["detections"]
    assert d["value"] == 173


@pytest.mark.parametrize("argv,option,bound", [
    (["run", "envs/macro.toml", "--seed", "-1"], "--seed", 0),
    (["demo", "--seed", "-2"], "--seed", 0),
    (["render", "envs/preview.toml", "--seed", "-1", "-o", "x.png"], "--seed", 0),
    (["eval", "random", "--env", "hri_sim/TagApproach-v0", "--seed", "-1"], "--seed", 0),
    (["eval", "random", "--env", "hri_sim/TagApproach-v0", "--episodes", "0"], "--episodes", 1),
    (["train", "hri_sim/TagApproach-v0", "--iterations", "0"], "--iterations", 1),
    (["train", "hri_sim/TagApproach-v0", "--eval-episodes", "-1"], "--eval-episodes", 0),
    (["bench", "env", "--seed", "-1"], "--seed", 0),
    (["tag", "decode", "x.png", "--max-frames", "0"], "--max-frames", 1),
    (["tag", "decode", "--camera", "-1"], "--camera", "in [0, 2147483647]"),
])
def test_integer_options_out_of_range_fail_at_parse_time_naming_the_option(argv, option, bound, capsys):
    with pytest.raises(SystemExit) as e:
        build_parser().parse_args(argv)
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    allowed = bound if isinstance(bound, str) else f">= {bound}"
    assert f"argument {option}: must be an integer {allowed}, got {argv[argv.index(option) + 1]}" in err


def test_a_non_integer_names_the_option_too(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["bench", "tags", "--seed", "one"])
    assert "argument --seed: must be an integer >= 0, got 'one'" in capsys.readouterr().err


def _readme_commands() -> tuple[list[str], list[str]]:
    """The ``hri-sim`` command lines of the README's command blocks (without those showing
    placeholders such as ``[--seed N]``), and every ``tag render`` and ``tag print`` it shows,
    inline code spans included (a span may wrap onto the next line)."""
    text = (REPO / "README.md").read_text("utf-8")
    lines, inside = [], False
    for ln in text.splitlines():
        if ln.startswith("```"):
            inside = not inside
        elif inside and ln.strip().startswith("hri-sim ") and "[" not in ln:
            lines.append(ln.strip())
    spans = [" ".join(s.split()) for s in re.findall(r"`(hri-sim tag (?:render|print) [^`]*)`", text)]
    return lines, [c for c in lines + spans if c.startswith(("hri-sim tag render", "hri-sim tag print"))]


def test_the_readme_command_lines_parse_and_its_tag_renders_and_prints_run(tmp_path, monkeypatch, capsys):
    """A command the README shows is one a user can paste: each line of its command blocks
    parses, and each ``tag render`` and ``tag print`` it shows runs (a card too large for its
    page would fail here)."""
    lines, runnable = _readme_commands()
    assert len(lines) >= 6 and sum(c.startswith("hri-sim tag print") for c in runnable) >= 2, (lines, runnable)
    for c in lines:
        args = build_parser().parse_args(shlex.split(c, comments=True)[1:])  # SystemExit (2) if refused
        assert callable(args.func), c
    monkeypatch.chdir(tmp_path)
    for c in runnable:
        assert main(shlex.split(c, comments=True)[1:]) == 0, c
    capsys.readouterr()


def test_version_is_the_installed_packages(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0 and capsys.readouterr().out.strip() == f"hri-sim {version('hri_sim')}"
