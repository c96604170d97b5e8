"""A Ctrl-C as an error of what it cut short: an extension module's import
turns the KeyboardInterrupt that lands in its initialisation into an
ImportError raised from it."""


def cut_short() -> ImportError:
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as ctrl_c:
            raise ImportError("initialization failed") from ctrl_c
    except ImportError as exc:
        return exc
