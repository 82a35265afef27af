"""The README's language section and the docstrings say what the code does."""
import importlib
import re
from pathlib import Path

from hri_sim.language import (
    DEFAULT_TIMEOUT,
    GRAMMAR,
    MACRO_IDS,
    MAX_SENTENCE_TOKENS,
    REPEAT_RANGE,
    SCALE_RANGE,
    Interpreter,
    SentenceAccepted,
    parameter_table_markdown,
    parse_sentence,
    token_table_markdown,
)

README = Path(__file__).resolve().parents[2] / "README.md"


def language_section():
    text = README.read_text(encoding="utf-8")
    match = re.search(r"<!-- section: language -->(.*?)<!-- end section: language -->", text, re.S)
    assert match, "README.md has no language section"
    return match.group(1)


def test_readme_shows_the_current_tables_and_grammar():
    section = language_section()
    assert token_table_markdown() in section, "regenerate the README token table with token_table_markdown()"
    assert parameter_table_markdown() in section, "regenerate the README table with parameter_table_markdown()"
    assert GRAMMAR in section


def test_readme_states_the_current_limits():
    section = language_section()
    assert f"`K` in [{REPEAT_RANGE[0]}, {REPEAT_RANGE[1]}]" in section
    assert f"factor in [{SCALE_RANGE[0]:g}, {SCALE_RANGE[1]:g}]" in section
    assert f"At most {MAX_SENTENCE_TOKENS} tokens" in section
    assert f"macro N (1 to {max(MACRO_IDS)})" in section
    assert f"timeout={DEFAULT_TIMEOUT}" in section


def test_parser_docstring_shows_the_grammar():
    parser = importlib.import_module("hri_sim.language.parser")
    assert GRAMMAR.replace("\n", "\n    ") in parser.__doc__


def readme_sentences():
    return [line.split("  ")[0].split() for line in language_section().splitlines()
            if line.startswith("start ")]


def test_every_readme_example_is_accepted_in_order():
    sentences = readme_sentences()
    assert len(sentences) >= 10
    it = Interpreter()  # in order, so the macro recorded in one example is there for the next
    t = 0.0
    for names in sentences:
        parse_sentence(names)
        events = []
        for name in names:
            events += it.feed(name, t)
            t += 1.0
        assert [type(e) for e in events] == [SentenceAccepted], (names, events)

