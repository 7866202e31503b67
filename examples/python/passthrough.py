"""The cost of crossing into Python: a pass-through function (docs/operators.md, Cost)."""

def passthrough(events):
    return events
