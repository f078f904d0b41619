"""The offline landmark parser: reads the instruction's own words, no model.

The instruction is cut into sequence segments (at 'then', 'finally', sentence ends), segments into clauses (at
commas or 'and' before a verb, and at subordinate markers such as 'after', 'before', 'once', 'on the way to'),
clauses into noun phrases (at verbs, motion prepositions, directions, distances and filler). A noun phrase keeps
its modifiers and relations ('bench near the fountain'). Travel order comes from three rules:
  * within a clause, a start ('from X') comes before what is passed ('past/via X') before the goal ('to X');
  * a clause led by 'after/once/when/passing/via' happens before the clause it hangs on, one led by
    'before/on the way to' after it;
  * a subordinate clause at the front of its segment, or set off by commas on both sides, hangs on the clause
    after it, otherwise on the clause before it ('stop at X after you pass Y' gives Y, X).
The project's landmark catalogue serves as a lexicon of nouns so that words like 'stop' in 'bus stop' or 'sign'
stay nouns; words it does not know are kept too, so free phrases ('the old oak') work.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field

from kiterunner.catalogue import landmark_types, prop_colours, prop_types
from kiterunner.language.extractor import InstructionParse, Landmark, LandmarkExtractor, normalise_phrase

START, PATH, GOAL = 0, 1, 2

# Multi-word and single-word cue table: phrase -> (kind, role). Longest match wins.
_CUES: dict[str, tuple[str, int | None]] = {}


def _cue(kind: str, role: int | None, *phrases: str) -> None:
    for phrase in phrases:
        _CUES[phrase] = (kind, role)


_cue("hard", None, "then", "and then", "after that", "and after that", "afterwards", "and afterwards", "finally",
     "and finally", "lastly", "and lastly", "subsequently", "followed by", "from there", "from here", "after this",
     "eventually", "and eventually", ".", ";", "!", "?", ":")
_cue("next", None, "next")
_cue("comma", None, ",")
_cue("and", None, "and", "or", "&", "as well as", "plus")
_cue("after", None, "after", "once", "when", "as soon as", "having", "whenever", "right after", "just after")
_cue("before", None, "before", "prior to", "on the way to", "on your way to", "on my way to", "on the way towards",
     "on your way towards", "on the way toward", "en route to", "on route to", "just before", "right before")
_cue("seq", GOAL, "until", "till", "up until", "until you", "until reaching", "as far as")
_cue("lead", PATH, "passing", "going past", "going through", "going by", "via", "by way of", "driving past",
     "walking past", "moving past", "passing by")
# Prepositions: strong ones set the role of the next phrase; weak ones keep a verb's role ('start at X').
_cue("prep", GOAL, "to", "towards", "toward", "into", "onto", "up to", "over to", "down to", "back to", "for")
_cue("prep", PATH, "past", "through", "across", "along", "around", "round", "over", "alongside", "between")
_cue("prep", START, "from", "starting from", "starting at", "beginning at", "beginning from", "out of")
_cue("weak", GOAL, "at", "near", "next to", "beside", "in front of", "close to", "behind", "opposite", "facing",
     "on", "in", "nearby", "across from", "up", "down")
_cue("weak", PATH, "by", "under", "beneath", "below", "underneath")
# Relations inside a noun phrase ('statue on the pedestal'); as a phrase's first word they act as prepositions.
_RELATIONS = {"near", "next to", "beside", "in front of", "close to", "behind", "opposite", "facing", "on", "by",
              "under", "beneath", "below", "underneath", "with", "of", "across from", "in", "alongside", "between"}
_cue("rel", None, "with", "of")

_VERB_ROLES: dict[str, int | None] = {}
for _w in ("pass", "passes", "passed", "cross", "crossing", "crossed", "circle", "circling", "skirt", "skirting",
           "overtake", "bypass"):
    _VERB_ROLES[_w] = PATH
for _w in ("reach", "reaching", "reached", "arrive", "arriving", "arrived", "get", "getting", "got", "stop",
           "stopping", "halt", "halting", "wait", "waiting", "visit", "visiting", "find", "finding", "see", "seeing",
           "spot", "spotting", "approach", "approaching", "end", "ending", "finish", "finishing", "park", "parking",
           "meet", "hit", "locate", "pause", "stay", "rest", "enter", "entering", "pull", "come", "coming"):
    _VERB_ROLES[_w] = GOAL
for _w in ("start", "starting", "begin", "beginning", "leave", "leaving", "depart", "departing", "exit"):
    _VERB_ROLES[_w] = START
for _w in ("go", "goes", "going", "gone", "went", "head", "heading", "walk", "walking", "drive", "driving", "move",
           "moving", "proceed", "proceeding", "continue", "continuing", "keep", "keeping", "turn", "turning",
           "follow", "following", "take", "taking", "make", "making", "navigate", "navigating", "travel",
           "travelling", "traveling", "ride", "riding", "roll", "rolling", "return", "returning", "bear", "veer",
           "swing", "carry", "look", "advance", "run", "steer", "guide", "bring", "lead", "cruise", "trundle",
           "wander", "step", "track", "aim", "push", "push on", "loop", "circle back", "double", "hang", "have",
           "do", "be", "is", "are", "will", "shall", "should", "must", "can", "could", "would", "may", "need",
           "want", "like", "try", "let", "let's", "help", "reverse", "back up", "drop"):
    _VERB_ROLES.setdefault(_w, None)

_DIRECTIONS = {"left", "right", "straight", "ahead", "forward", "forwards", "onward", "onwards", "backward",
               "backwards", "back", "north", "south", "east", "west", "northeast", "northwest", "southeast",
               "southwest", "northward", "southward", "eastward", "westward", "northwards", "southwards",
               "eastwards", "westwards", "clockwise", "anticlockwise", "counterclockwise", "sharp", "slight",
               "slightly", "hard", "u-turn", "uturn", "left-hand", "right-hand", "sideways", "away", "about"}
_FILLER = {"please", "kindly", "just", "now", "first", "firstly", "also", "again", "still", "all", "way", "you",
           "you've", "you're", "you'll", "your", "yourself", "i", "i'd", "i'm", "me", "my", "we", "us", "our", "it",
           "its", "it's", "there", "here", "robot", "ok", "okay", "so", "but", "which", "who", "not", "don't",
           "without", "soon", "too", "even", "very", "bit", "while", "as", "if", "has", "had", "been", "being",
           "yes", "hey", "hi", "thanks", "thank", "off", "out", "side", "hand", "them", "they", "where", "what"}
_cue("drop", None, "right away", "all the way", "on the way", "along the way", "as well", "if you can", "for me",
     "make sure", "go ahead", "a bit", "a little", "for a bit", "for a while", "once more", "one more time")
_ARTICLES = {"the", "a", "an", "this", "that", "these", "those", "your", "my", "our", "another", "each"}
# Words that name no landmark on their own ('the path', 'the second left', 'the far end').
_GENERIC = {"path", "paths", "road", "roads", "trail", "trails", "track", "way", "route", "street", "lane",
            "corner", "side", "end", "area", "place", "spot", "direction", "left", "right", "there", "it", "one",
            "ones", "first", "second", "third", "fourth", "fifth", "last", "next", "other", "same", "far", "near",
            "main", "edge", "front", "middle", "centre", "center", "point", "position", "location", "destination",
            "goal", "turn", "turning", "junction", "intersection", "crossing", "ground", "terrain", "grass"}
_SIZE_WORDS = {"small", "large", "big", "tall", "short", "little", "huge", "tiny", "long", "wide", "narrow", "old",
               "new", "dark", "light", "bright", "pale"}
_COLOUR_WORDS = {"red", "blue", "green", "yellow", "orange", "white", "black", "grey", "gray", "brown", "bronze",
                 "purple", "pink", "silver", "gold", "golden", "olive", "beige", "tan"}

_NUMBER = (r"(?:\d+(?:[.,]\d+)?|a few|a couple of|a couple|several|a|one|two|three|four|five|six|seven|eight|nine|"
           r"ten|eleven|twelve|fifteen|twenty|thirty|forty|fifty|sixty|seventy|eighty|ninety|hundred|a hundred|"
           r"one hundred|two hundred)")
_UNIT = (r"(?:m|metres?|meters?|km|kilometres?|kilometers?|ft|feet|foot|yards?|yds?|steps?|paces?|s|sec|secs|"
         r"seconds?|minutes?|mins?|blocks?)")
_DISTANCE = re.compile(rf"\b(?:for\s+)?(?:another\s+|about\s+|around\s+|roughly\s+|approximately\s+|some\s+|"
                       rf"only\s+|just\s+|~\s*)?{_NUMBER}(?:\s+or\s+so)?\s*(?:more\s+)?{_UNIT}\b(?:\s+or\s+so)?")
_SIDE = re.compile(r"\b(?:on|to|at|from)\s+(?:your|the|my|its|our)\s+(?:left|right)(?:[- ]hand)?(?:\s+side)?\b"
                   r"|\b(?:keeping|keep)\s+(?:it|them)\s+(?:on\s+)?(?:your\s+)?(?:left|right)\b"
                   r"|\b(?:the\s+)?(?:far|near|other|left|right|back|front)\s+(?:side|end)\s+of\b"
                   r"|\b(?:at\s+)?the\s+end\s+of\s+the\s+(?:path|road|trail|street|lane)\b")
_TOKEN = re.compile(r"[a-z0-9]+(?:['\-][a-z0-9]+)*|[,;.!?:&]")


@functools.cache
def catalogue_lexicon() -> tuple[frozenset[str], frozenset[str]]:
    """Landmark nouns (single words and multi-word names) and colour/size adjectives from the catalogue."""
    names: set[str] = set()
    adjectives = set(_SIZE_WORDS | _COLOUR_WORDS)
    for entry in landmark_types().values():
        for name in [entry.name, *entry.synonyms]:
            names.add(" ".join(name.lower().split()))
        adjectives.update(c for c in entry.colours if c)
        adjectives.update(s for s in entry.sizes if s)
    for prop in prop_types():
        names.add(prop.replace("_", " "))
        adjectives.update(c for c in prop_colours(prop) if " " not in c)
    return frozenset(names), frozenset(adjectives)


@dataclass
class _Clause:
    kind: str = "main"  # "main", "after" (happens before its host) or "before" (happens after its host)
    after_comma: bool = False
    ends_with_comma: bool = False
    started: bool = False
    phrases: list[tuple[int, str]] = field(default_factory=list)

    def ordered(self) -> list[str]:
        return [p for _, p in sorted(self.phrases, key=lambda rp: rp[0])]


class RuleBasedExtractor(LandmarkExtractor):
    """Offline parser of the instruction's words; understands sequencing ('then', 'after you pass', 'before
    reaching', 'on the way to', 'via', 'until', lists) and drops verbs, directions, distances and filler."""

    def __init__(self) -> None:
        names, self._adjectives = catalogue_lexicon()
        self._multiword_nouns = {tuple(n.split()) for n in names if " " in n}
        self._nouns = {n.split()[-1] for n in names}
        self._cue_keys = {tuple(k.split()): v for k, v in _CUES.items()}
        self._verb_keys = {tuple(k.split()) for k in _VERB_ROLES if " " in k}
        self._max_len = max(len(k) for k in [*self._cue_keys, *self._multiword_nouns, *self._verb_keys])

    # -- tokens --------------------------------------------------------------------------------------------------

    def _tokens(self, instruction: str) -> list[tuple[str, str, int | None]]:
        """(text, kind, role) tokens: kinds are the cue kinds, 'noun' (a catalogue name), 'verb', 'drop', 'det',
        'word'."""
        text = instruction.lower().replace("\u2019", "'").replace("\u2018", "'")
        text = _SIDE.sub(" ", text)
        text = _DISTANCE.sub(" ", text)
        words = _TOKEN.findall(text)
        out: list[tuple[str, str, int | None]] = []
        i = 0
        while i < len(words):
            for n in range(min(self._max_len, len(words) - i), 0, -1):
                key = tuple(words[i:i + n])
                if key in self._multiword_nouns or (n > 1 and key[-1].endswith("s")
                                                    and key[:-1] + (key[-1][:-1],) in self._multiword_nouns):
                    out.append((" ".join(key), "noun", None))
                    break
                if key in self._cue_keys:
                    kind, role = self._cue_keys[key]
                    out.append((" ".join(key), kind, role))
                    break
                if n > 1 and key in self._verb_keys:
                    out.append((" ".join(key), "verb", _VERB_ROLES[" ".join(key)]))
                    break
                if n == 1:
                    out.append((key[0], self._word_kind(key[0]), _VERB_ROLES.get(key[0])))
            i += n
        return out

    def _word_kind(self, word: str) -> str:
        if word in _ARTICLES:
            return "det"
        if word in _VERB_ROLES:
            return "verb"
        if word in self._nouns or word.rstrip("s") in self._nouns:
            return "noun"
        if word in _DIRECTIONS or all(part in _DIRECTIONS for part in word.split("-")):
            return "drop"
        if word in _FILLER or (word.endswith("ly") and len(word) > 4 and word not in self._adjectives):
            return "drop"
        return "word"

    # -- parsing -------------------------------------------------------------------------------------------------

    def parse(self, instruction: str) -> InstructionParse:
        return InstructionParse(tuple(Landmark(p) for p in self._parse(instruction) if p))

    def _parse(self, instruction: str) -> list[str]:
        tokens = self._tokens(instruction)
        segments: list[list[_Clause]] = [[_Clause()]]
        np: list[str] = []
        state = {"role": None, "weak": None, "verb_role": None, "det": False}

        def clause() -> _Clause:
            return segments[-1][-1]

        def close_np() -> None:
            words = list(np)
            np.clear()
            state["det"] = False
            while words and (words[-1] in _RELATIONS or words[-1] in _ARTICLES or words[-1] == "and"):
                words.pop()
            phrase = normalise_phrase(" ".join(words))
            if not phrase or all(w in _GENERIC or w in _ARTICLES or w.isdigit() for w in phrase.split()):
                return
            role = state["role"]
            if role is None:
                role = state["verb_role"] if state["verb_role"] is not None else state["weak"]
            clause().phrases.append((GOAL if role is None else role, phrase))

        def new_clause(kind: str = "main", after_comma: bool = False) -> None:
            close_np()
            state.update(role=None, weak=None, verb_role=None)
            segments[-1].append(_Clause(kind=kind, after_comma=after_comma))

        def next_significant(i: int) -> tuple[str, str, int | None] | None:
            for tok in tokens[i + 1:]:
                if tok[1] not in ("comma", "and") and not (tok[1] == "drop"):
                    return tok
            return None

        def starts_clause(tok: tuple[str, str, int | None] | None) -> bool:
            return tok is not None and tok[1] in ("verb", "after", "before", "seq", "lead")

        i = -1
        while i + 1 < len(tokens):
            i += 1
            text, kind, role = tokens[i]
            if kind == "hard" or (kind == "next" and not np and not state["det"]):
                close_np()
                segments.append([_Clause()])
                state.update(role=None, weak=None, verb_role=None)
            elif kind == "comma":
                if starts_clause(next_significant(i)):
                    clause().ends_with_comma = True
                    new_clause(after_comma=True)
                else:
                    close_np()
            elif kind == "and":
                if np and all(w in self._adjectives for w in np):  # 'black and white gate'
                    np.append(text)
                elif starts_clause(next_significant(i)):
                    new_clause()
                else:
                    close_np()
            elif kind in ("after", "before"):
                after_comma = not clause().started and (clause().after_comma or len(segments[-1]) == 1)
                if not clause().started and not clause().phrases:
                    clause().kind = kind
                    clause().after_comma = after_comma or clause().after_comma
                else:
                    new_clause(kind=kind)
                clause().started = True
            elif kind == "seq":
                new_clause()
                state["role"] = role
                clause().started = True
            elif kind == "lead":
                close_np()
                if not clause().started:
                    clause().kind = "after"
                state["role"] = role
                clause().started = True
            elif kind in ("prep", "weak", "rel"):
                if np and text in _RELATIONS:
                    np.append(text)
                    continue
                close_np()
                if kind == "prep":
                    state["role"] = role
                elif kind == "weak":
                    state["weak"] = role
                clause().started = True
            elif kind == "verb" and not ((np or state["det"]) and text in self._nouns):
                close_np()
                state.update(role=None, weak=None, verb_role=role)
                clause().started = True
            elif kind == "drop":
                close_np()
            elif kind == "det":
                if np and np[-1] not in _RELATIONS and np[-1] != "and":
                    close_np()
                if np:
                    np.append(text)
                state["det"] = True
            else:  # a noun or an unknown word: part of a landmark phrase
                if (kind == "word" and not np and not state["det"] and not clause().started
                        and i + 1 < len(tokens) and tokens[i + 1][1] in ("det", "prep", "weak", "drop", "lead")):
                    # An unknown word opening a clause before an article or preposition is an imperative verb.
                    state.update(role=None, weak=None, verb_role=None)
                    clause().started = True
                    continue
                np.append(text)
                clause().started = True
        close_np()
        return [p for segment in segments for p in self._order(segment)]

    @staticmethod
    def _order(clauses: list[_Clause]) -> list[str]:
        """Travel order of a segment's clauses: subordinate clauses placed around the main clause they hang on."""
        mains = [k for k, c in enumerate(clauses) if c.kind == "main"]
        if not mains:
            return [p for c in clauses for p in c.ordered()]
        before_host: dict[int, list[int]] = {k: [] for k in mains}
        after_host: dict[int, list[int]] = {k: [] for k in mains}
        for k, c in enumerate(clauses):
            if c.kind == "main":
                continue
            prev_main = max((m for m in mains if m < k), default=None)
            next_main = min((m for m in mains if m > k), default=None)
            if prev_main is None:
                host = next_main
            elif next_main is None:
                host = prev_main
            else:
                host = next_main if (c.after_comma and c.ends_with_comma) else prev_main
            (before_host if c.kind == "after" else after_host)[host].append(k)
        order: list[str] = []
        for m in mains:
            for k in before_host[m]:
                order.extend(clauses[k].ordered())
            order.extend(clauses[m].ordered())
            for k in after_host[m]:
                order.extend(clauses[k].ordered())
        return order
