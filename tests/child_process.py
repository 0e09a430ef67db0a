"""A helper of the tests that start the command line in a child process."""
import signal


def default_sigint():
    """``preexec_fn`` of such a child: SIGINT to its default before exec, as a
    terminal's Ctrl-C finds it.  A shell without job control starts
    background commands with SIGINT ignored, and an ignored signal stays
    ignored across exec: a suite started with ``&`` would otherwise send
    Ctrl-C to a run that cannot hear it."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
