"""Landmark extraction: the offline parser's sequencing rules, the instruction sets and the `landmarks` command
(the LLM backend is in test_language_llm.py, the parser's reading of people's instructions in
test_language_parse.py)."""

from __future__ import annotations

import io
import json

import pytest

from kiterunner.cli import main
from kiterunner.errors import KiterunnerError
from kiterunner.language import NoLandmarkError, RuleBasedExtractor, make_extractor, normalise_phrase
from kiterunner.language.instruction_set import heldout_by_rule, load_instruction_set


@pytest.fixture(scope="module")
def parser() -> RuleBasedExtractor:
    return RuleBasedExtractor()


# -- offline parser ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("instruction, expected", [
    # plain sequencing: then, commas, semicolons, 'and', 'first ... finally'
    ("Go to the old well, then the wooden bridge, then the barn.", ["old well", "wooden bridge", "barn"]),
    ("Visit the pond, the orchard and the greenhouse.", ["pond", "orchard", "greenhouse"]),
    ("Drive to the kiosk; turn at the statue; stop at the gate.", ["kiosk", "statue", "gate"]),
    ("First find the scarecrow and finally stop at the tractor.", ["scarecrow", "tractor"]),
    # 'after' in the middle puts the clause it introduces first
    ("Stop at the red van after you pass the lamp post.", ["lamp post", "red van"]),
    ("Halt beside the shed once you have passed the well and the silo.", ["well", "silo", "shed"]),
    ("After passing the fountain, stop at the bench.", ["fountain", "bench"]),
    # 'before' puts its clause last, whether it comes first or last
    ("Before reaching the barn, go past the silo.", ["silo", "barn"]),
    ("Go past the silo before you reach the barn.", ["silo", "barn"]),
    # 'on the way to', 'via', 'past', 'passing'
    ("On the way to the chapel, pass the oak and the well.", ["oak", "well", "chapel"]),
    ("Pass the oak on the way to the chapel.", ["oak", "chapel"]),
    ("Go to the chapel via the old mill.", ["old mill", "chapel"]),
    ("Walk to the chapel past the cemetery gate.", ["cemetery gate", "chapel"]),
    ("Drive to the depot, passing the water tower.", ["water tower", "depot"]),
    # 'until', 'once you reach', 'from ... to'
    ("Keep going straight until you reach the hedge, then turn to the gazebo.", ["hedge", "gazebo"]),
    ("Once you reach the gazebo, turn left toward the pergola.", ["gazebo", "pergola"]),
    ("Turn left toward the pergola once you reach the gazebo.", ["gazebo", "pergola"]),
    ("Drive to the pergola from the gazebo.", ["gazebo", "pergola"]),
    # a subordinate clause set off by commas hangs on the clause after it
    ("Go to the gate, after passing the hut, stop at the well.", ["gate", "hut", "well"]),
])
def test_sequencing_constructions(parser, instruction, expected):
    assert parser.extract(instruction) == expected


@pytest.mark.parametrize("instruction, expected", [
    # verbs, directions, distances, politeness and generic route words are not landmarks
    ("Please kindly head north-east for about 25 metres, then turn sharp right at the blue mailbox.",
     ["blue mailbox"]),
    ("Could you drive 100 feet forward along the path and stop at the yellow tractor?", ["yellow tractor"]),
    ("Take the second left after the tall pine and make your way to the shed.", ["tall pine", "shed"]),
    ("Keep the pond on your left and continue slowly to the red barn.", ["pond", "red barn"]),
    # modifiers and relations stay with their noun, written as the user wrote them (lower-cased, no article)
    ("Go to the Large Blue Solar Panel next to the statue on the pedestal.",
     ["large blue solar panel next to the statue on the pedestal"]),
    ("Stop at the black and white gate.", ["black and white gate"]),
    # catalogue names keep nouns that look like verbs ('bus stop', 'sign')
    ("Stop at the bus stop, then turn left at the sign.", ["bus stop", "sign"]),
    # an unknown imperative verb opening a clause is dropped
    ("Zoom past the rusty barrel and trundle over to the haystack.", ["rusty barrel", "haystack"]),
])
def test_drops_what_is_not_a_landmark(parser, instruction, expected):
    assert parser.extract(instruction) == expected


@pytest.mark.parametrize("instruction", ["Go straight for 20 metres and turn left.", "Please stop.",
                                         "turn around, then head north", ""])
def test_no_landmark_is_a_clear_error(parser, instruction):
    with pytest.raises(NoLandmarkError, match="names no landmark"):
        parser.extract(instruction)


def test_normalise_phrase():
    assert normalise_phrase("  The  Red Bollard. ") == "red bollard"
    assert normalise_phrase("a statue on the pedestal") == "statue on the pedestal"


def test_instruction_set_is_big_varied_and_split_by_rule(parser):
    examples = load_instruction_set()
    assert len(examples) >= 120
    assert all(3 <= len(ex.landmarks) <= 5 for ex in examples)
    held = [ex for ex in examples if ex.split == "heldout"]
    assert all(heldout_by_rule(ex.id) == (ex.split == "heldout") for ex in examples)
    assert 0.35 <= len(held) / len(examples) <= 0.45
    words = " ".join(" ".join(ex.landmarks) for ex in examples)
    for synonym in ("bollard", "sculpture", "telephone box", "photovoltaic panel"):
        assert synonym in words


def test_instruction_set_rejects_a_broken_file(tmp_path):
    bad = tmp_path / "set.json"
    bad.write_text(json.dumps({"instructions": [{"id": 2, "split": "dev", "instruction": "x", "landmarks": ["x"]}]}))
    with pytest.raises(KiterunnerError, match="against the rule"):
        load_instruction_set(bad)
    bad.write_text("{not json")
    with pytest.raises(KiterunnerError, match="unreadable"):
        load_instruction_set(bad)


def test_language_never_imports_the_simulator():
    import subprocess
    import sys

    code = ("import sys, kiterunner.language, kiterunner.language.llm, kiterunner.language.cli; "
            "kiterunner.language.RuleBasedExtractor().extract('go to the gate'); "
            "assert not [m for m in sys.modules if m.startswith('kiterunner.world')], 'world imported'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_factory():
    offline = make_extractor()
    assert isinstance(offline.inner, RuleBasedExtractor) and offline.place_filter.weight.shape == (384,)
    with pytest.raises(KiterunnerError, match="unknown landmark backend"):
        make_extractor("gpt5000")


# -- command line --------------------------------------------------------------------------------------------------

def test_cli_prints_landmarks(capsys):
    assert main(["landmarks", "Stop at the kiosk after you pass the statue."]) == 0
    assert capsys.readouterr().out.splitlines() == ["statue", "kiosk"]
    assert main(["landmarks", "Stop at the kiosk after you pass the statue.", "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == ["statue", "kiosk"]


def test_cli_reads_standard_input(capsys, monkeypatch):
    monkeypatch.setattr("sys.stdin", io.StringIO("go to the gate then the kiosk\nvisit the red car\n"))
    assert main(["landmarks", "--json"]) == 0
    assert [json.loads(line) for line in capsys.readouterr().out.splitlines()] == [["gate", "kiosk"], ["red car"]]


def test_cli_no_landmark_exits_2_with_one_line(capsys, monkeypatch):
    assert main(["landmarks", "turn left and go 20 m"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "names no landmark" in err
    monkeypatch.setattr("sys.stdin", io.StringIO("go to the gate\nturn left\n"))
    assert main(["landmarks"]) == 2
    captured = capsys.readouterr()
    assert captured.out.splitlines() == ["gate", ""]  # outputs stay aligned with the input lines
    assert "input line(s) 2" in captured.err
