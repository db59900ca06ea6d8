"""Free-text object labels of a capture (labels.json): whether a label names its object, and the noun
phrase a question can use."""

from __future__ import annotations

import re

# A label made only of these words (and numbers) says that there is an object, not which one.
_GENERIC_WORDS = frozenset("a an the one single some this that object objects item items thing things instance "
                           "instances unknown unidentified unspecified generic misc miscellaneous other no number "
                           "id nr".split())
# Words that say a label is a stand-in for a missing name ("single object (not named in source)").
_PLACEHOLDER = re.compile(r"\b(?:unnamed|nameless|not\s+named|no\s+name|name\s+unknown|unlabell?ed|not\s+labell?ed|"
                          r"placeholder|n/?a|tbd|todo|none|null)\b", re.IGNORECASE)


def names_object(label: str | None) -> bool:
    """Whether a free-text label (labels.json) names its object, so that a question can use it: not empty,
    no placeholder for a missing name ("unnamed", "not named", "n/a", ...), and not only generic words and
    numbers ("object 3", "single object", "unknown item")."""
    if label is None or not label.strip() or _PLACEHOLDER.search(label):
        return False
    words = re.findall(r"[^\W\d_]+", label.lower())
    return any(w not in _GENERIC_WORDS for w in words)


def object_name(label: str | None) -> str | None:
    """The noun phrase a question names an object by from its free-text label (labels.json): the label
    without asides in parentheses ("white bowl (the file says mug)" → "white bowl"), or None when what
    remains does not name the object (`names_object`: "single object (not named in source)")."""
    name = " ".join(re.sub(r"\([^()]*\)", " ", label or "").split())
    return name if names_object(name) else None
