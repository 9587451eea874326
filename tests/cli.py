"""``frog`` as a user runs it, in this process: the exit status and the parsed JSON the
command printed (or its text, stdout then stderr, when it printed no JSON)."""
from __future__ import annotations

import json


def frog_json(argv, capsys) -> tuple[int, dict | str]:
    """Run ``frog argv`` (:func:`reliability.cli.main`) and return ``(rc, JSON or text)``."""
    from reliability.cli import main

    capsys.readouterr()
    rc = main(argv)
    cap = capsys.readouterr()
    try:
        return rc, json.loads(cap.out)
    except ValueError:
        return rc, cap.out + cap.err
