"""Seed lists on the scripts' command lines: `41-50`, `1,2,3` or a mix, `1-3,7,9-10`."""


def seeds_of(text):
    """The seeds of `text`, in its order: ranges `a-b` (both ends included) and single seeds, comma-separated."""
    out = []
    for part in text.split(","):
        lo, _, hi = part.strip().partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out
