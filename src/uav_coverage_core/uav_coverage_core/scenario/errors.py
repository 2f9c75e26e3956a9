"""The one error a bad scenario raises, naming the source and every problem found."""
from __future__ import annotations

MAX_LISTED = 20     # problems a ScenarioError message lists; the rest are counted


class ScenarioError(ValueError):
    """A scenario that cannot be used. ``problems`` lists ``(field_path, reason)``; the message
    names the source (file path or ``<dict>``) and every problem."""

    def __init__(self, source: str, problems: list[tuple[str, str]]):
        self.source = source
        self.problems = list(problems)
        lines = [f"{path or '(top level)'}: {reason}" for path, reason in self.problems[:MAX_LISTED]]
        if len(self.problems) > MAX_LISTED:
            lines.append(f"... and {len(self.problems) - MAX_LISTED} more")
        if len(self.problems) == 1:
            msg = f"scenario {source}: {lines[0]}"
        else:
            msg = (f"scenario {source}: {len(self.problems)} problems:\n"
                   + "\n".join(f"  - {ln}" for ln in lines))
        super().__init__(msg)
