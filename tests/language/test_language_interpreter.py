"""The interpreter: sentence assembly, rejection, timeouts and macros."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hri_sim.language import (
    program_length,
    DEFAULT_TIMEOUT, TOKENS, ExecuteMacro, GoToDepth, Imperative, Interpreter, ParseError,
    RecordMacro, Repeat, ScaleParameter, SentenceAccepted, SentenceRejected, SetParameter, TokenIgnored, expand_macros,
    token_by_name,
)


def show(interpreter, sentence, t0=0.0, dt=1.0):
    """Feed the space-separated token names one per ``dt`` seconds; all events in order."""
    events = []
    for i, name in enumerate(sentence.split()):
        events += interpreter.feed(name, t0 + i * dt)
    return events


def test_accepts_a_sentence_at_go():
    it = Interpreter()
    assert it.feed("start", 0.0) == []
    assert it.in_sentence
    assert it.feed("forward", 1.0) == []
    assert it.feed("and", 2.0) == []
    assert it.feed("take_picture", 3.0) == []
    [event] = it.feed(token_by_name("go"), 4.0)
    assert event == SentenceAccepted(
        (Imperative("forward"), Imperative("take_picture")), 4.0,
        (Imperative("forward"), Imperative("take_picture")),
        tuple(token_by_name(n) for n in "start forward and take_picture go".split()))
    assert not it.in_sentence and it.pending == ()


def test_tokens_outside_a_sentence_are_ignored_with_a_reason():
    it = Interpreter()
    [event] = it.feed("forward", 0.0)
    assert isinstance(event, TokenIgnored) and event.token.name == "forward"
    assert "outside a sentence" in event.reason and "'start'" in event.reason
    events = show(it, "start stop go go", t0=1.0)
    assert [type(e) for e in events] == [SentenceAccepted, TokenIgnored]


def test_rejects_at_the_first_card_that_breaks_the_sentence():
    it = Interpreter()
    events = show(it, "start forward forward")
    [event] = events
    assert isinstance(event, SentenceRejected)
    assert "expected 'and' or 'go'" in event.reason
    assert [t.name for t in event.tokens] == ["start", "forward", "forward"]
    assert event.t == 2.0 and not it.in_sentence
    # what follows is outside any sentence until the next start
    assert isinstance(it.feed("go", 3.0)[0], TokenIgnored)


def test_nothing_of_a_rejected_sentence_runs():
    it = Interpreter()
    # a good first statement, a number out of range in the second: the whole sentence goes
    [event] = show(it, "start record macro_1 forward end and set velocity 9 go")
    assert isinstance(event, SentenceRejected) and "velocity must be in" in event.reason
    assert it.macros == {}  # the recording did not take effect either


def test_a_number_is_judged_only_once_complete():
    it = Interpreter()
    assert show(it, "start set distance 0") == []   # 0 m is too close, but 0.5 m is fine
    [event] = show(it, "point 5 go", t0=10.0)
    assert event.commands == (SetParameter("distance", 0.5),)


def test_cancel_discards_the_sentence():
    it = Interpreter()
    [event] = show(it, "start forward and cancel")
    assert event.reason == "cancelled by the diver"
    assert [t.name for t in event.tokens] == ["start", "forward", "and", "cancel"]


def test_a_new_start_restarts():
    it = Interpreter()
    events = show(it, "start forward start stop go")
    assert isinstance(events[0], SentenceRejected) and "new 'start'" in events[0].reason
    assert [t.name for t in events[0].tokens] == ["start", "forward"]
    assert events[1].commands == (Imperative("stop"),)


def test_timeout_rejects_a_sentence_that_never_ends():
    it = Interpreter()
    show(it, "start forward")                   # last token at t = 1 s
    assert it.poll(1.0 + DEFAULT_TIMEOUT) == []  # not more than the timeout yet
    [event] = it.poll(1.0 + DEFAULT_TIMEOUT + 0.5)
    assert isinstance(event, SentenceRejected) and event.reason.startswith("timed out")
    assert event.t == 1.0 + DEFAULT_TIMEOUT
    assert [t.name for t in event.tokens] == ["start", "forward"]
    assert not it.in_sentence


def test_timeout_is_reported_before_the_late_token_and_is_configurable():
    it = Interpreter(timeout=5.0)
    show(it, "start forward")
    events = it.feed("go", 7.0)
    assert [type(e) for e in events] == [SentenceRejected, TokenIgnored]
    assert events[0].t == 6.0 and "5 s" in events[0].reason
    # each token restarts the clock
    assert show(it, "start forward and stop go", t0=10.0, dt=4.5)[0].commands == (
        Imperative("forward"), Imperative("stop"))


def test_record_then_execute_macro():
    it = Interpreter()
    [recorded] = show(it, "start record macro_3 forward and increase velocity 5 0 percent end go")
    assert recorded.commands == ()  # recording runs nothing
    assert recorded.parsed == (RecordMacro(3, (Imperative("forward"), ScaleParameter("velocity", 1.5))),)
    assert it.macros == {3: (Imperative("forward"), ScaleParameter("velocity", 1.5))}
    [run] = show(it, "start execute macro_3 and hover go", t0=100.0)
    assert run.commands == (Imperative("forward"), ScaleParameter("velocity", 1.5), Imperative("hover"))


def test_repeat_of_a_macro_and_recording_in_the_same_sentence():
    it = Interpreter()
    [event] = show(it, "start record macro_1 turn_left and forward end and execute macro_1 repeat 4 go")
    assert event.commands == (Repeat(4, (Imperative("turn_left"), Imperative("forward"))),)


def test_macros_hold_what_their_macros_held_when_recorded():
    it = Interpreter()
    show(it, "start record macro_1 ascend end go")
    show(it, "start record macro_2 execute macro_1 and goto depth 2 end go", t0=10.0)
    show(it, "start record macro_1 descend end go", t0=20.0)   # re-recording replaces
    [event] = show(it, "start execute macro_2 and execute macro_1 go", t0=30.0)
    assert event.commands == (Imperative("ascend"), GoToDepth(2.0), Imperative("descend"))


def test_executing_an_unrecorded_macro_rejects():
    # Rejected as soon as the macro is named (no sentence that goes on from there is valid),
    # not at go: the go that follows is a card outside any sentence.
    it = Interpreter()
    rejected, ignored = show(it, "start forward and execute macro_5 go")
    assert isinstance(rejected, SentenceRejected) and [tok.name for tok in rejected.tokens][-1] == "macro_5"
    assert rejected.reason == "macro 5 has not been recorded (recorded: none yet)"
    assert isinstance(ignored, TokenIgnored) and ignored.token.name == "go"
    # A macro recorded earlier in the same sentence may be executed in it.
    [ok] = show(it, "start record macro_5 turn_left end and execute macro_5 go", t0=10.0)
    assert isinstance(ok, SentenceAccepted) and ok.commands == (Imperative("turn_left"),)


def test_macros_that_repeat_macros_are_bounded_once_unrolled():
    # Each sentence is valid and short, but a macro repeating the last one 99 times, nested,
    # would unroll to 99**k commands: the sentence that passes the bound is rejected whole.
    it = Interpreter()
    [ok] = show(it, "start record macro_1 turn_left repeat 9 9 end go")
    assert isinstance(ok, SentenceAccepted)
    [too] = show(it, "start record macro_2 execute macro_1 repeat 9 9 end go", t0=20.0)
    assert isinstance(too, SentenceRejected)
    assert too.reason == "macro 2 would hold 9801 commands with its repeats unrolled; at most 1000"
    [run] = show(it, "start execute macro_1 repeat 9 go", t0=40.0)   # 99 * 9 = 891 commands: taken
    assert isinstance(run, SentenceAccepted) and program_length(run.commands) == 891
    [bad] = show(it, "start execute macro_1 repeat 1 1 go", t0=60.0)  # 99 * 11 = 1089: refused
    assert isinstance(bad, SentenceRejected)
    assert bad.reason == "the sentence would run 1089 commands with its repeats unrolled; at most 1000"


def test_expand_macros_does_not_modify_its_input():
    table = {1: (Imperative("stop"),)}
    program, new = expand_macros((RecordMacro(2, (Imperative("hover"),)),), table)
    assert program == () and new == {1: (Imperative("stop"),), 2: (Imperative("hover"),)}
    assert table == {1: (Imperative("stop"),)}
    with pytest.raises(ParseError, match=r"macro 4 has not been recorded \(recorded: 1\)"):
        expand_macros((Repeat(2, (ExecuteMacro(4),)),), table)


def test_bad_arguments():
    with pytest.raises(ValueError, match="timeout must be a positive"):
        Interpreter(timeout=0)
    it = Interpreter()
    it.feed("start", 5.0)
    with pytest.raises(ValueError, match="t must not decrease"):
        it.feed("forward", 4.0)
    with pytest.raises(ValueError, match="t must be a finite"):
        it.poll(float("nan"))
    with pytest.raises(ValueError, match="unknown token name"):
        it.feed("forwards", 6.0)


def test_reset_forgets_sentence_and_macros():
    it = Interpreter()
    show(it, "start record macro_1 stop end go")
    show(it, "start forward", t0=10.0)
    it.reset()
    assert not it.in_sentence and it.macros == {}


EXECUTABLE = (Imperative, SetParameter, ScaleParameter, GoToDepth, Repeat)


def _executable(commands):
    return all(isinstance(c, EXECUTABLE) and (not isinstance(c, Repeat) or _executable(c.commands))
               for c in commands)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(st.tuples(st.sampled_from(TOKENS), st.floats(0.0, 30.0)), max_size=40))
def test_random_streams_give_only_events(stream):
    it = Interpreter()
    t = 0.0
    for token, dt in stream:
        t += dt
        for event in it.feed(token, t):
            assert isinstance(event, (SentenceAccepted, SentenceRejected, TokenIgnored))
            assert event.t <= t
            if isinstance(event, SentenceAccepted):
                assert _executable(event.commands)
                assert event.tokens[0].name == "start" and event.tokens[-1].name == "go"
            if isinstance(event, SentenceRejected):
                assert event.reason
    assert all(_executable(body) for body in it.macros.values())


def test_the_macros_view_shows_later_recordings():
    it = Interpreter()
    view = it.macros
    for i, tok in enumerate("start record macro_1 turn_left end go".split()):
        it.feed(tok, float(i))
    assert dict(view) == {1: (Imperative("turn_left"),)}


def test_a_macro_executed_inside_its_own_recording_is_rejected_when_named():
    """Recorded earlier in the sentence means a recording that has ended: executing the macro
    being recorded cannot become valid, and is said at once, not at go."""
    it = Interpreter()
    events = show(it, "start record macro_1 execute macro_1")
    assert [type(e) for e in events] == [SentenceRejected] and events[0].t == 4.0
    assert events[0].reason == "macro 1 has not been recorded (recorded: none yet)"
    # Recorded and ended first, it runs.
    events = show(Interpreter(), "start record macro_1 forward end and execute macro_1 go")
    assert [type(e) for e in events] == [SentenceAccepted]


def test_a_sentence_at_the_token_limit_without_go_is_rejected_then():
    it = Interpreter()
    events = show(it, "start " + "forward and " * 31 + "forward", dt=0.1)
    assert [type(e) for e in events] == [SentenceRejected]
    assert events[0].reason == "sentence is 64 tokens long without 'go'; at most 64 are accepted"
    assert not it.in_sentence


def test_what_is_no_token_of_the_language_is_refused_by_name():
    from hri_sim.language import Token, TokenClass, parse_sentence
    from hri_sim.language.tokens import tokens_from_names

    fake = Token("forward", TokenClass.NUMERIC, 31, "fake")
    with pytest.raises(ValueError, match=r"^token must be a token of the language \(or its name\), got Token"):
        Interpreter().feed(fake, 0.0)
    with pytest.raises(ParseError, match=r"^token 1: Token\(.*\) is not a token of the language"):
        parse_sentence([token_by_name("start"), fake, token_by_name("go")])
    for bad, match in ((None, "got NoneType"), (5, "got int")):
        with pytest.raises(ParseError, match=f"^tokens must be a sequence of tokens or names, {match}$"):
            parse_sentence(bad)
    with pytest.raises(ValueError, match="^names must be a list of token names, got NoneType$"):
        tokens_from_names(None)
