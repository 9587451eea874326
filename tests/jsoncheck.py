"""One key per number: the check every command's JSON output must pass (issue 14)."""
from __future__ import annotations

import json
from collections import defaultdict


def duplicated_values(obj) -> list[list[str]]:
    """JSON pointers of every object or array (with more than one entry, not all null)
    that appears, identical, under more than one key — the same numbers said twice."""
    seen: dict[str, list[str]] = defaultdict(list)

    def walk(o, path):
        if isinstance(o, dict):
            items = list(o.items())
        elif isinstance(o, list):
            items = list(enumerate(o))
        else:
            return
        if len(items) > 1 and any(v is not None for _, v in items):
            seen[json.dumps(o, sort_keys=True)].append(path or "/")
        for k, v in items:
            walk(v, f"{path}/{k}")

    walk(obj, "")
    return [paths for paths in seen.values() if len(paths) > 1]


def assert_one_key_per_number(obj, fmt: str) -> None:
    assert obj.get("format") == fmt, (obj.get("format"), fmt)
    dups = duplicated_values(obj)
    assert not dups, f"the same values under several keys: {dups[:5]}"
