"""Suite-wide guard: no test may leave this process's SIGINT or SIGTERM handling changed.

A changed handler outlives the test: the commands later tests start inherit an ignored SIGINT
(tests/test_interrupt.py's children then ignored their Ctrl-C). A test that changes it fails here,
and the handler is put back so that the tests after it run as before.
"""
import signal

import pytest

SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: this process's SIGINT handler as the suite starts
SIGINT_AT_START = signal.getsignal(signal.SIGINT)


@pytest.fixture(autouse=True)
def _signal_handlers_kept():
    before = {s: signal.getsignal(s) for s in SIGNALS}
    yield
    changed = {s: signal.getsignal(s) for s in SIGNALS if signal.getsignal(s) != before[s]}
    for s in changed:
        signal.signal(s, before[s])
    assert not changed, "the test left signal handlers changed: " + ", ".join(
        f"{signal.Signals(s).name} {before[s]!r} -> {h!r}" for s, h in changed.items())


@pytest.fixture
def sigint_default():
    """SIGINT handled by Python (KeyboardInterrupt) for the test, as in a terminal, then as before.

    For the tests whose truth depends on it: the commands they start inherit it (an ignored SIGINT
    stays ignored in a child, and Python keeps it so), and the suite itself may have been started
    with SIGINT ignored (see :func:`pytest_terminal_summary`)."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def pytest_terminal_summary(terminalreporter):
    """Say when the suite started with SIGINT ignored: inherited from how it was started (a command
    put in the background, ``cmd &``, by a shell without job control, e.g. in a script or a
    ``( ... )`` subshell); the commands the tests start then inherit it, except under ``sigint_default``."""
    if SIGINT_AT_START == signal.SIG_IGN:
        terminalreporter.write_line("note: this pytest process started with SIGINT ignored (inherited from the "
                                    "shell that started it in the background)")
