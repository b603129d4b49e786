"""What the tests that start ``sphsw`` in a child process share."""
import signal


def default_signals():
    """``preexec_fn`` of such a child: SIGINT and SIGQUIT back to their defaults. A suite run
    from a background job (``cmd &``) hands them on ignored, Python then keeps SIGINT ignored,
    and a test that sends it would see the run finish with exit 0."""
    for sig in (signal.SIGINT, signal.SIGQUIT):
        signal.signal(sig, signal.SIG_DFL)
