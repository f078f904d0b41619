"""The offline parser's reading of instructions as people write them: each structure the parser is built around
(goal first, order by reference, negation scopes, route surfaces, gerunds, compounds, qualifiers, repeated
mentions, 'the blue one', typos, list markers), tried on sentences that are in neither instruction set; and the
people-written instruction set itself."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from kiterunner.catalogue import landmark_types_for
from kiterunner.cli import main
from kiterunner.errors import ConfigError, KiterunnerError
from kiterunner.language import InstructionParse, Landmark, RuleBasedExtractor, make_extractor
from kiterunner.language.instruction_set import heldout_by_draw, load_instruction_set


@pytest.fixture(scope="module")
def parser() -> RuleBasedExtractor:
    return RuleBasedExtractor()


@pytest.mark.parametrize("instruction, landmarks", [
    # the goal stated first, the way after
    ("The barn is your destination; get there via the silo.", ["silo", "barn"]),
    ("Reach the windmill. On your way, look at the well.", ["well", "windmill"]),
    ("Your goal is the greenhouse. Go past the pond and then the orchard to get there.",
     ["pond", "orchard", "greenhouse"]),
    ("End at the tractor; begin by visiting the scarecrow.", ["scarecrow", "tractor"]),
    ("To reach the chapel, first go around the well and then past the oak.", ["well", "oak", "chapel"]),
    ("I'll wait at the barn. Get there by going past the silo.", ["silo", "barn"]),
    # order given by reference rather than position
    ("Go to the pond, and before that, the mailbox.", ["mailbox", "pond"]),
    ("See the silo and the barn, in that order.", ["silo", "barn"]),
    ("Visit the silo, the barn and the pond in reverse order.", ["pond", "barn", "silo"]),
    ("Stop at the chapel, having first passed the oak.", ["oak", "chapel"]),
    ("The barn after the silo.", ["silo", "barn"]),
    ("Finish at the barn. Before it: the silo. First: the gate.", ["gate", "silo", "barn"]),
    ("Go to the barn. Actually, first go to the well, then the barn.", ["well", "barn"]),
    # gerunds and words that are not places
    ("Stop at the barn after inspecting the tractor.", ["tractor", "barn"]),
    ("Go to the pond and wait there, then head to the barn instead.", ["pond", "barn"]),
    ("Hello! Maybe go to the silo first, and then the barn, thanks.", ["silo", "barn"]),
    # compound names and qualifiers stay one landmark
    ("Go past the bus stop sign and stop at the picnic table near the oak.",
     ["bus stop sign", "picnic table near the oak"]),
    ("Park next to the red car beside the phone box.", ["red car beside the phone box"]),
    # one landmark mentioned twice in a row counts once; a later return is a visit
    ("Go to the well, and after the well, the barn.", ["well", "barn"]),
    ("Head for the silo. At the silo, turn right and go to the barn.", ["silo", "barn"]),
    ("Start at the barn, go to the well, and come back to the barn.", ["barn", "well", "barn"]),
    ("The blue car is where I parked. Pass the well, then go to the car.", ["well", "blue car"]),
    # 'the blue one', ordinals
    ("Pass the white gate and the green one, then stop at the barn.", ["white gate", "green gate", "barn"]),
    ("Go past the statue, the bronze one, and stop at the well.", ["bronze statue", "well"]),
    ("Pass the first bench, then the second, and stop at the well.", ["first bench", "second bench", "well"]),
    # typos of catalogue words, casing, chat shorthand, list markers, arrows
    ("GO TO THE FOUNTIAN THEN THE KISOK", ["fountain", "kiosk"]),
    ("drive 2 the watter tank n then the cabbin pls", ["water tank", "cabin"]),
    ("1) the signpost 2) the straw bale 3) the shed", ["signpost", "straw bale", "shed"]),
    ("gate -> hay bale -> cabin", ["gate", "hay bale", "cabin"]),
    ("Head to the picnic table. Before you get there, stop at the slide.", ["slide", "picnic table"]),
    ("Please take me to the bench that is near the statue.", ["bench near the statue"]),
    ("Drive down the dirt track, past the round bale, and halt at the storage tank.", ["round bale", "storage tank"]),
    # more styles: ordinal list words, questions, goal sentences, surfaces with edges
    ('Ok so first of all go to the fountain, second the statue, and third the kiosk.', ['fountain', 'statue', 'kiosk']),
    ('Would it be possible to go to the water tank and after that to the cabin?', ['water tank', 'cabin']),
    ('You must pass the gate before reaching the hut.', ['gate', 'hut']),
    ('Hut. Gate before it.', ['gate', 'hut']),
    ('i need the robot at the shed, go via the solar panel please', ['solar panel', 'shed']),
    ('Go to the kiosk near the bus stop and wait.', ['kiosk near the bus stop']),
    ('Take the left path around the lake to the picnic bench.', ['picnic bench']),
    ('Could you stop at the slide? Before that, pass the fountain and the statue.', ['fountain', 'statue', 'slide']),
    ('Visit the car, but first the telephone box.', ['telephone box', 'car']),
    ('The route: gate, water tank, cabin.', ['gate', 'water tank', 'cabin']),
    ('Pass by the benches and then turn towards the large fountain.', ['benches', 'large fountain']),
    ('When you reach the fountain, continue to the kiosk, and stop there.', ['fountain', 'kiosk']),
    ('Head toward the hay bales and stop at the one closest to the cabin.',
     ['hay bales', 'hay bale closest to the cabin']),
    ('Walk along the meadow edge to the red barrier post.', ['red barrier post']),
    # old-style instructions keep working
    ("Stop at the kiosk after you pass the statue and the picnic table.", ["statue", "picnic table", "kiosk"]),
    ("Before reaching the gate, go past the phone booth and the signpost.", ["phone booth", "signpost", "gate"]),
])
def test_ordered_landmarks(parser, instruction, landmarks):
    assert parser.extract(instruction) == landmarks


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    ("Go to the barn but not by the pond.", ["barn"], ["pond"]),
    ("Head for the silo and stay away from the tractors.", ["silo"], ["tractors"]),
    ("Get to the chapel without going near the well.", ["chapel"], ["well"]),
    ("Take the way past the oak rather than the one past the pond, and stop at the barn.", ["oak", "barn"],
     ["pond"]),
    ("Skipping the silo, go straight to the barn.", ["barn"], ["silo"]),
    ("Avoid the well and the pond; go to the barn via the oak.", ["oak", "barn"], ["well", "pond"]),
    ("Go to the yellow tractor instead of the red one.", ["yellow tractor"], ["red tractor"]),
    ("Pass the silo. Not the big one, the small one. Then stop at the barn.", ["small silo", "barn"],
     ["big silo"]),
    ("Drive to the barn, keeping well clear of the fountain and the statue.", ["barn"], ["fountain", "statue"]),
    ("Go around the pond, not through it, to the barn.", ["pond", "barn"], []),
    ("Drive to the barn but do not go through it, then head for the silo.", ["barn", "silo"], []),
    ("The pond is muddy, keep clear of it, and go to the barn.", ["barn"], ["pond"]),
    ('Drive over to the cistern, go around it, and then head to the red post, skipping the hay bale.',
     ['cistern', 'red post'], ['hay bale']),
    ('Go straight to the gate; do not stop at the kiosk or the statue.', ['gate'], ['kiosk', 'statue']),
    ('Reach the sedan, passing the phone booth, but avoid the fountain.', ['phone booth', 'sedan'], ['fountain']),
    ("I'd rather you didn't go near the kiosk. Head to the bus stop.", ['bus stop'], ['kiosk']),
    ('Go to the big hay bale, not the small one.', ['big hay bale'], ['small hay bale']),
    ("Go to the bench near the fountain, not the one near the statue.", ["bench near the fountain"],
     ["bench near the statue"]),
])
def test_avoided_landmarks_are_not_visited(parser, instruction, landmarks, avoid):
    reading = parser.parse(instruction)
    assert reading.phrases == landmarks
    assert reading.avoid_phrases == avoid


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    ("Alright, here's what we're doing: bus stop, then the kiosk, then we finish at the grey statue.",
     ['bus stop', 'kiosk', 'grey statue'], []),
    ('Go past both the kiosk and the phone booth, then stop.',
     ['kiosk', 'phone booth'], []),
    ('Move to the solar collector; the cistern comes next; end by the shed.',
     ['solar collector', 'cistern', 'shed'], []),
    ('From where you are, go to the gateway and then turn towards the hut.',
     ['gateway', 'hut'], []),
    ('Get me to the hut, not via the tank but via the signpost.',
     ['signpost', 'hut'], ['tank']),
    ("Go to the gate. Don't forget to pass the red post first.",
     ['red post', 'gate'], []),
    ('Navigate towards the monument, go around it clockwise, and head to the booth.',
     ['monument', 'booth'], []),
    ("please go by the statue on the way to the kiosk but don't go past the fountain",
     ['statue', 'kiosk'], ['fountain']),
    ('Head for the slide, making a detour round the fountain.',
     ['fountain', 'slide'], []),
    ('The kiosk, please, but go past the phone box beforehand.',
     ['phone box', 'kiosk'], []),
    ('After the statue, and before the kiosk, stop at the fountain.',
     ['statue', 'fountain', 'kiosk'], []),
    ('Stop first at the bench and then at the trash can.',
     ['bench', 'trash can'], []),
    ('Go back to the gate after you have been to the hut.',
     ['hut', 'gate'], []),
    ('Please drive up to the water tower, circle it, and return to the gate.',
     ['water tower', 'gate'], []),
    ('Go around the hedge and then through the gate to the kiosk.',
     ['hedge', 'gate', 'kiosk'], []),
    ('Continue to the car park sign, but stay away from the parked car.',
     ['car park sign'], ['parked car']),
    ('Visit the fountain; on the way back, stop at the slide.',
     ['fountain', 'slide'], []),
    ('Head over to the bale of straw beside the cabin and wait there for me.',
     ['bale of straw beside the cabin'], []),
    ('Drive to the gate while keeping clear of the rocks and the solar panels.',
     ['gate'], ['rocks', 'solar panels']),
    ('Take a right at the fountain and go all the way to the bus stop.',
     ['fountain', 'bus stop'], []),
    ('Your final stop should be the phone booth; visit the kiosk before it.',
     ['kiosk', 'phone booth'], []),
    ('Pass through the archway and proceed to the water tank, avoiding the meadow.',
     ['archway', 'water tank'], []),
    ('Go to the hay bale, the one by the fence.',
     ['hay bale by the fence'], []),
    ("Go on to the statue after you've seen the fountain and the kiosk.",
     ['fountain', 'kiosk', 'statue'], []),
    ('Go to the news stand near the car, then to the bus stop.',
     ['news stand near the car', 'bus stop'], []),
    ('The shed, then the gate, and finally the water tank, but skip the hay bale.',
     ['shed', 'gate', 'water tank'], ['hay bale']),
    ("I want to see the slide; I don't want to go near the fountain.",
     ['slide'], ['fountain']),
    ('Follow the trail north to the cabin, then take the road to the gate.',
     ['cabin', 'gate'], []),
    ('The fountain is off limits today; go to the statue and then the kiosk.',
     ['statue', 'kiosk'], ['fountain']),
    ('Visit the slide, the kiosk and the phone booth, except the kiosk.',
     ['slide', 'phone booth'], ['kiosk']),
    ('The hay bales should be avoided. Head to the water tower.',
     ['water tower'], ['hay bales']),
    ('Bypass the cistern and go directly to the hut.',
     ['hut'], ['cistern']),
    ('Robot, you go now to gate, after to cabin, and finish to tank.',
     ['gate', 'cabin', 'tank'], []),
    ('Is it possible to drive to the red post and then to the gateway?',
     ['red post', 'gateway'], []),
    ('Go in front of the statue and then to the left of the kiosk.',
     ['statue', 'kiosk'], []),
    ('Take me on a tour: fountain first, statue second, slide third.',
     ['fountain', 'statue', 'slide'], []),
    ('Starting at the phone booth, head to the fountain, then stop at the bus shelter.',
     ['phone booth', 'fountain', 'bus shelter'], []),
    ('Go up to the solar array and past it to the signpost.',
     ['solar array', 'signpost'], []),
    ('Stop by the picnic benches, after going past the slide and before reaching the kiosk.',
     ['slide', 'picnic benches', 'kiosk'], []),
    ('Head to the sculpture, then over to the snack kiosk, and park beside the yellow automobile.',
     ['sculpture', 'snack kiosk', 'yellow automobile'], []),
    ('Go to the cabin, stay on the dirt trail, and keep away from the barrier.',
     ['cabin'], ['barrier']),
    ('Leave the gate behind you and drive to the tank.',
     ['gate', 'tank'], []),
    ('Head to the tall signpost beside the green gate, then to the small cabin.',
     ['tall signpost beside the green gate', 'small cabin'], []),
    ('First stop: the kiosk. Second stop: the fountain. Last stop: the gate.',
     ['kiosk', 'fountain', 'gate'], []),
    ('Destination - the bus shelter. Via - the phone booth and the statue.',
     ['phone booth', 'statue', 'bus shelter'], []),
    ('Avoid the statue, the fountain and the kiosk, and go to the car.',
     ['car'], ['statue', 'fountain', 'kiosk']),
    ('go to gate. then cabin. then tank. stop.',
     ['gate', 'cabin', 'tank'], []),
    ('Drive across the meadow to the round bale and then along the trail to the hut.',
     ['round bale', 'hut'], []),
    ('Once at the kiosk, continue to the fountain, and from the fountain go to the statue.',
     ['kiosk', 'fountain', 'statue'], []),
    ('Can you go past the rocks and stop by the hay bale near the shed?',
     ['rocks', 'hay bale near the shed'], []),
    ('Go to the monument; afterwards the news stand; and finally the bus stop.',
     ['monument', 'news stand', 'bus stop'], []),
    ('Go to the kiosk (the red one) and then the gate.',
     ['red kiosk', 'gate'], []),
    ('Head to the car to the left of the kiosk.',
     ['car to the left of the kiosk'], []),
    ('Go to the fountain and the statue, but visit the statue first.',
     ['statue', 'fountain'], []),
    ('Head straight for the fountain, do a loop around it and come back to the gate.',
     ['fountain', 'gate'], []),
    ('Stop 5 metres before the gate.',
     ['gate'], []),
    ('Go to the booth which is next to the bus stop.',
     ['booth next to the bus stop'], []),
    ('Go to the kiosk/booth and wait.',
     ['kiosk'], []),
    ("I'd like the robot to end its trip at the shelter after passing the sculpture.",
     ['sculpture', 'shelter'], []),
    ('Please do not use the lawn; take the paved path to the statue.',
     ['statue'], []),
    ("Go past the 'blue' car to the gate.",
     ['blue car', 'gate'], []),
    ('Drive to the fountain. Wait. Then the statue. Wait. Then the gate.',
     ['fountain', 'statue', 'gate'], []),
    ('Okay: first the red bollard, then the solar panel; after the solar panel, the gate; end at the shed.',
     ['red bollard', 'solar panel', 'gate', 'shed'], []),
    ('Go find the green signpost and, after that, the round bale.',
     ['green signpost', 'round bale'], []),
    ('Just head to the fountain please.',
     ['fountain'], []),
    ("Let's go to the slide; we'll pass the picnic table on the way.",
     ['picnic table', 'slide'], []),
    ('Go to the statue and then to the fountain; avoid the area near the kiosk.',
     ['statue', 'fountain'], ['kiosk']),
    ('Head towards the storage tank, turning left at the hut.',
     ['hut', 'storage tank'], []),
    ('Navigate to the gateway, passing between the hay bale and the cabin.',
     ['hay bale', 'cabin', 'gateway'], []),
    ('Drive to the parked car but keep your distance from the fountain.',
     ['parked car'], ['fountain']),
    ('Take the quickest route to the kiosk, which means going past the statue.',
     ['statue', 'kiosk'], []),
    ('We need to end up at the gate eventually. Start by heading to the water tank, then swing past the hut.',
     ['water tank', 'hut', 'gate'], []),
    ('The cabin is the last place to visit. Before it, stop at the hay bale, and before the hay bale, the signpost.',
     ['signpost', 'hay bale', 'cabin'], []),
    ('Scoot over to the telephone box, then zip across to the sedan.',
     ['telephone box', 'sedan'], []),
    ('Your mission: reach the monument without passing the kiosk. Use the paved path.',
     ['monument'], ['kiosk']),
    ('Ok I need two things: first, go to the slide; second, go to the bench near the slide.',
     ['slide', 'bench near the slide'], []),
    ('Please proceed along the trail past the cabin, keep going past the water tower, and stop when you reach '
     'the gate.',
     ['cabin', 'water tower', 'gate'], []),
    ("Go past the kiosk. Don't stop there. Continue to the fountain and stop.",
     ['kiosk', 'fountain'], []),
    ('Head out to the far gate, the green one, passing the solar panels on the way.',
     ['solar panels', 'green gate'], []),
    ("I'd love a tour of the park: start at the statue, see the fountain, and end at the kiosk.",
     ['statue', 'fountain', 'kiosk'], []),
    ('Would you mind heading for the straw bale and then, if possible, the storage tank?',
     ['straw bale', 'storage tank'], []),
    ("Hit the signpost, then the gate, and we're done.",
     ['signpost', 'gate'], []),
    ('Please go to the picnic table. Oh, and before that, could you check the trash can?',
     ['trash can', 'picnic table'], []),
    ('Final destination is the shed; pass the red bollard and the cistern but avoid the straw bales.',
     ['red bollard', 'cistern', 'shed'], ['straw bales']),
    ("Go to the kiosk that's next to the statue, not the one by the gate.",
     ['kiosk next to the statue'], ['kiosk by the gate']),
    ("Go to the bench. It's next to the fountain.",
     ['bench next to the fountain'], []),
    ('Get to the car quickly, passing neither the kiosk nor the fountain.',
     ['car'], ['kiosk', 'fountain']),
    ('The route should take in the statue and the slide before finishing at the gate.',
     ['statue', 'slide', 'gate'], []),
    ("Head to the sign board; from there, it's a short drive to the booth.",
     ['sign board', 'booth'], []),
    ('Start off at the green gate, roll over to the cistern, and call it a day at the wooden hut.',
     ['green gate', 'cistern', 'wooden hut'], []),
    ('Drive to the kiosk, which is beside the fountain, then on to the slide.',
     ['kiosk beside the fountain', 'slide'], []),
    ('Stop at the second kiosk you see.',
     ['second kiosk'], []),
    ('Go and see the big statue and the small fountain, then come back to the start.',
     ['big statue', 'small fountain'], []),
    ("Travel to the water tank; you'll need to pass the gate to get there.",
     ['gate', 'water tank'], []),
    ('Pass the telephone booth and the kiosk, keeping the fountain at a distance, and stop at the slide.',
     ['telephone booth', 'kiosk', 'slide'], ['fountain']),
    ('Your first stop is the kiosk, your second the fountain, and your last the gate.',
     ['kiosk', 'fountain', 'gate'], []),
    ('Visit the hut on the hill, then the tank at the bottom.',
     ['hut on the hill', 'tank at the bottom'], []),
    ('Get close to the statue, then approach the phone booth slowly.',
     ['statue', 'phone booth'], []),
    ('Make sure you pass the fountain before you reach the kiosk.',
     ['fountain', 'kiosk'], []),
    ('Swing around the signpost, avoiding the solar panels, and finish by the shed.',
     ['signpost', 'shed'], ['solar panels']),
    ('Please go first to the cabin and only then to the straw bale.',
     ['cabin', 'straw bale'], []),
    ('Go to the statue. Go to the fountain. Go to the kiosk.',
     ['statue', 'fountain', 'kiosk'], []),
    ('Kiosk first, then bus stop, avoid the fountain pls',
     ['kiosk', 'bus stop'], ['fountain']),
    ('On reaching the gate, turn towards the water tower and stop there.',
     ['gate', 'water tower'], []),
    ('Go towards the fountain and stop just before you get to it.',
     ['fountain'], []),
    ("Circle back to the gate once you've reached the solar panel.",
     ['solar panel', 'gate'], []),
    ('Head for the shed by going past the hay bale and the water tank, avoiding the red post.',
     ['hay bale', 'water tank', 'shed'], ['red post']),
    ('Up to the kiosk, then down to the bus stop.',
     ['kiosk', 'bus stop'], []),
    ('Hurry to the blue booth!',
     ['blue booth'], []),
    ('A quick one: statue then gate.',
     ['statue', 'gate'], []),
    ("You're going to the slide. Take the path by the picnic tables.",
     ['slide'], []),
    ('To the phone booth and back to the fountain, please.',
     ['phone booth', 'fountain'], []),
    ('I want you at the cistern. No detours, no stops at the hut.',
     ['cistern'], ['hut']),
    ('Pass the kiosk, then take the second right to the statue.',
     ['kiosk', 'statue'], []),
    ('Get to the green kiosk from the grey fountain.',
     ['grey fountain', 'green kiosk'], []),
    ('Aim for the monument, but on the way, stop briefly at the booth.',
     ['booth', 'monument'], []),
    ('Go all the way to the gate, ignoring the kiosk.',
     ['gate'], ['kiosk']),
    ("Go to the bus stop. Don't go to the phone booth.",
     ['bus stop'], ['phone booth']),
    ('At the end, you should be standing next to the red car.',
     ['red car'], []),
    ('Start at the car, go around the fountain twice, and come to rest at the slide.',
     ['car', 'fountain', 'slide'], []),
    ('Drive to the solar panel behind the cabin and then past the tank to the gate.',
     ['solar panel behind the cabin', 'tank', 'gate'], []),
    ("I'd prefer it if you went past the statue rather than the fountain on the way to the kiosk.",
     ['statue', 'kiosk'], ['fountain']),
    ('Drive over the meadow, through the gateway, and stop at the big hay bale.',
     ['gateway', 'big hay bale'], []),
    ('the robot must go from the kiosk to the statue and from there to the bus stop',
     ['kiosk', 'statue', 'bus stop'], []),
    ('Drive past a couple of benches and a trash can, then park at the yellow car.',
     ['benches', 'trash can', 'yellow car'], []),
    ('Please head over towards the large blue solar panel; once there, continue to the white gate.',
     ['large blue solar panel', 'white gate'], []),
    ('Proceed straight until the fountain, then veer off toward the news stand, skipping the statue entirely.',
     ['fountain', 'news stand'], ['statue']),
    ('Avoid passing the water tower; instead, go round by the hay bales to the cabin.',
     ['hay bales', 'cabin'], ['water tower']),
    ('Visit each of these: the slide, the fountain, the statue.',
     ['slide', 'fountain', 'statue'], []),
    ('Stop near the signpost after you have driven along the trail past the round bale.',
     ['round bale', 'signpost'], []),
    ('Make your way across to the far side of the park and stop at the gate.',
     ['gate'], []),
    ('Could you please first visit the kiosk, then go past the bus shelter, and finally get to the red phone box?',
     ['kiosk', 'bus shelter', 'red phone box'], []),
    ('Take a look at the statue and then come to the picnic table.',
     ['statue', 'picnic table'], []),
    ('Pass the kiosk and head to the slide, but not via the fountain or the statue.',
     ['kiosk', 'slide'], ['fountain', 'statue']),
    ('Finish next to the cabin; start by driving past the solar array and then the cistern.',
     ['solar array', 'cistern', 'cabin'], []),
    ('Drive to the statue. Now go to the kiosk. Now go to the gate.',
     ['statue', 'kiosk', 'gate'], []),
    ('head north to the gate, continue past it to the water tower and stop beside it',
     ['gate', 'water tower'], []),
    ('Stop at the barn, having passed the silo, and then wait at the gate.',
     ['silo', 'barn', 'gate'], []),
    ('Kindly navigate to the grey bus shelter, passing by the fountain basin on the left.',
     ['fountain basin', 'grey bus shelter'], []),
    ('Go to the automobile parked beside the kiosk, then return to the water feature.',
     ['automobile parked beside the kiosk', 'water feature'], []),
    ('Proceed to the archway; do not enter it. Then go to the cistern.',
     ['archway', 'cistern'], []),
    ("Move to the stall next to the statue, and then to the children's slide.",
     ['stall next to the statue', "children's slide"], []),
    ('Pass by all the benches and stop at the monument.',
     ['benches', 'monument'], []),
    ('The destination is the bale of hay. The route passes the gate.',
     ['gate', 'bale of hay'], []),
    ('Go to the straw bale and wait until I come.',
     ['straw bale'], []),
    ('Drive out to the storage tank, loop around it, and head back to the shed.',
     ['storage tank', 'shed'], []),
    ('I need you to go to three places: the gate, the tank and the cabin.',
     ['gate', 'tank', 'cabin'], []),
    ("Stop at the kiosk, but make sure you've passed the sculpture and the phone box before.",
     ['sculpture', 'phone box', 'kiosk'], []),
    ('Can you stop at the picnic table nearest the slide, please?',
     ['picnic table nearest the slide'], []),
    ('Turn around, go back past the statue, and stop at the fountain.',
     ['statue', 'fountain'], []),
    ('The tractor should stay on your left and the silo must be avoided; go to the barn.',
     ['tractor', 'barn'], ['silo']),
    ('Go to the kiosk. The statue is on the way.',
     ['statue', 'kiosk'], []),
    ("You'll see the fountain on your right; keep going to the bus stop.",
     ['fountain', 'bus stop'], []),
    ('Where is the slide? Take me there.',
     ['slide'], []),
    ('Pass the signpost, then the hay bale, before arriving at the cabin.',
     ['signpost', 'hay bale', 'cabin'], []),
    ('Take me to the water tower. I want to see the round bale on the way.',
     ['round bale', 'water tower'], []),
    ('Go to the kiosk but stop at the statue first.',
     ['statue', 'kiosk'], []),
    ('Head to the shed and then go to the gate, going around the water tank rather than past the solar panel.',
     ['shed', 'water tank', 'gate'], ['solar panel']),
    ('Go to the bench and sit there. Then go to the fountain.',
     ['bench', 'fountain'], []),
    ("Pass the picnic table; it's the brown one near the slide.",
     ['brown picnic table near the slide'], []),
    ('Stop at whichever kiosk is closest to the gate.',
     ['kiosk closest to the gate'], []),
    ('Go to the car, the red one, not the blue one.',
     ['red car'], ['blue car']),
    ("Please don't drive on the grass; go along the path to the kiosk.",
     ['kiosk'], []),
    ('After going by the fountain, the statue and the kiosk, end at the bus stop.',
     ['fountain', 'statue', 'kiosk', 'bus stop'], []),
    ('Start at the cistern and finish at the shed, visiting the hay bale in between.',
     ['cistern', 'hay bale', 'shed'], []),
    ("The bus shelter is where we're headed; pass the slide first.",
     ['slide', 'bus shelter'], []),
    ('Target is the red kiosk. Get there past the fountain.',
     ['fountain', 'red kiosk'], []),
    ("I'm trying to get to the cabin. Could you go via the water tank?",
     ['water tank', 'cabin'], []),
    ('Ultimately the robot should be at the gate, having visited the kiosk on the way.',
     ['kiosk', 'gate'], []),
    ('Visit the slide, but only after the fountain.',
     ['fountain', 'slide'], []),
    ('The statue comes after the kiosk.',
     ['kiosk', 'statue'], []),
    ('Do the kiosk before the statue.',
     ['kiosk', 'statue'], []),
    ('Visit the hut second and the gate first.',
     ['gate', 'hut'], []),
    ('Under no circumstances should you pass the fountain. Go to the bus stop.',
     ['bus stop'], ['fountain']),
    ('The fountain is slippery, stay away from it, and go to the kiosk.',
     ['kiosk'], ['fountain']),
    ("You mustn't go past the cistern on the way to the shed.",
     ['shed'], ['cistern']),
    ('Drive along the gravel road to the big hay bale.',
     ['big hay bale'], []),
    ('Go down the lane to the white gate.',
     ['white gate'], []),
    ('Before heading to the gate, stop by the phone booth.',
     ['phone booth', 'gate'], []),
    ('While passing the statue, look left; then stop at the kiosk.',
     ['statue', 'kiosk'], []),
    ('Go to the gate post and then the fence post.',
     ['gate post', 'fence post'], []),
    ('Stop at the kiosk window.',
     ['kiosk window'], []),
    ('The route goes fountain, statue, kiosk.',
     ['fountain', 'statue', 'kiosk'], []),
    ('Start with the signpost. End with the hut. In between, the water tank.',
     ['signpost', 'water tank', 'hut'], []),
    ('GATE, THEN KIOSK, THEN STATUE.',
     ['gate', 'kiosk', 'statue'], []),
    ('Go To The Red Phone Box, Then The Blue Car.',
     ['red phone box', 'blue car'], []),
    ('go 2 the fountian then 2 the statu',
     ['fountain', 'statue'], []),
    ('plz go past teh kiosk and stop at bus stop',
     ['kiosk', 'bus stop'], []),
    ('pass hay bale, stop water tank',
     ['hay bale', 'water tank'], []),
    ('1. gate 2. signpost 3. cabin',
     ['gate', 'signpost', 'cabin'], []),
    ('- fountain - kiosk - gate',
     ['fountain', 'kiosk', 'gate'], []),
    ('Step 1: go to the slide. Step 2: go to the bench. Step 3: stop at the gate.',
     ['slide', 'bench', 'gate'], []),
    ('fountain>statue>kiosk',
     ['fountain', 'statue', 'kiosk'], []),
    ('kisok, statue, fountain (avoid the car)',
     ['kiosk', 'statue', 'fountain'], ['car']),
    ('go to the bus shleter',
     ['bus shelter'], []),
    ('stop at the pichnic table',
     ['picnic table'], []),
    ('Go to the sign post, then the water tank.',
     ['signpost', 'water tank'], []),
    ('drive to the straw bale ,then the shed',
     ['straw bale', 'shed'], []),
    ('Head to the Solar Panel and then the Cistern!!!',
     ['solar panel', 'cistern'], []),
    ('gate; tank; hut',
     ['gate', 'tank', 'hut'], []),
    ('first gate second cabin third tank',
     ['gate', 'cabin', 'tank'], []),
    ('Visit: fountain, kiosk. Avoid: statue, car.',
     ['fountain', 'kiosk'], ['statue', 'car']),
])
def test_more_styles(parser, instruction, landmarks, avoid):
    reading = parser.parse(instruction)
    assert (reading.phrases, reading.avoid_phrases) == (landmarks, avoid)


# General constructions, written as new sentences (not from either instruction set). Conventions: 'X or Y' takes
# the first alternative (the other is neither visited nor avoided); a correction ('no wait', 'I mean', 'or rather')
# replaces the landmark just named; a count word ('both', 'all') is dropped but a number is kept ('two hay bales');
# "don't stop at X" avoids X unless the route is told to go by it.
@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # relative clauses: about a landmark they describe it, about a surface they describe the way
    ("Go to the kiosk that sells ice cream and then to the gate.", ["kiosk", "gate"], []),
    ("Stop at the bench which is by the fountain.", ["bench by the fountain"], []),
    ("Find the statue that stands in front of the cabin.", ["statue in front of the cabin"], []),
    ("Head for the signpost which shows the way to the car park, then the bus stop.", ["signpost", "bus stop"], []),
    ("Follow the path that goes past the slide and stop at the phone box.", ["slide", "phone box"], []),
    ("Go to the kiosk where they sell papers, then stop at the bench.", ["kiosk", "bench"], []),
    # prepositional relations stay with their landmark
    ("Park in front of the bench behind the cabin.", ["bench behind the cabin"], []),
    ("Go to the statue between the fountain and the kiosk.", ["statue between the fountain and the kiosk"], []),
    ("Stop at the hay bale on the other side of the fence.", ["hay bale on the other side of the fence"], []),
    ("Drive to the water tank beyond the hut.", ["water tank beyond the hut"], []),
    ("Wait at the bus stop across the street from the fountain.", ["bus stop across the street from the fountain"],
     []),
    # distances and turns are not landmarks
    ("Turn left after the kiosk, 20 m later the bench.", ["kiosk", "bench"], []),
    ("Go straight for about fifty metres, turn right at the statue and stop by the slide.", ["statue", "slide"], []),
    ("Take the second left after the gate, then after 10 m you'll see the water tank; stop there.",
     ["gate", "water tank"], []),
    ("Head north past the signpost, then bear right towards the cabin.", ["signpost", "cabin"], []),
    # corrections
    ("Go to the fountain. Actually, the statue first.", ["statue", "fountain"], []),
    ("Go to the fountain, no wait, the statue.", ["statue"], []),
    ("Go to the kiosk, sorry, I mean the phone booth.", ["phone booth"], []),
    ("Stop at the bench, or rather at the picnic table.", ["picnic table"], []),
    # lists with bullets, numbers and new lines
    ("- the gate\n- the kiosk\n- the fountain", ["gate", "kiosk", "fountain"], []),
    ("* signpost\n* hay bale\n* cabin", ["signpost", "hay bale", "cabin"], []),
    ("\u2022 bus stop \u2022 slide \u2022 statue", ["bus stop", "slide", "statue"], []),
    ("1. the fountain 2. the bench 3. the car", ["fountain", "bench", "car"], []),
    ("Route:\nfountain\nkiosk\ngate", ["fountain", "kiosk", "gate"], []),
    ("First the hut. Second the water tank. Third the gate.", ["hut", "water tank", "gate"], []),
    # filler words and politeness
    ("Um, so, like, go to the fountain, uh, and then the kiosk please.", ["fountain", "kiosk"], []),
    ("Hey robot, could you please kindly head over to the slide? Thanks a lot!", ["slide"], []),
    ("Er, I guess go past the bench and, hmm, stop at the statue I think.", ["bench", "statue"], []),
    # ALL CAPS and no punctuation
    ("GO PAST THE GATE AND STOP AT THE CABIN", ["gate", "cabin"], []),
    ("go to the fountain then the statue then the kiosk and stop", ["fountain", "statue", "kiosk"], []),
    ("start at the gate go past the hay bale stop at the hut", ["gate", "hay bale", "hut"], []),
    ("AVOID THE FOUNTAIN AND GO TO THE BENCH", ["bench"], ["fountain"]),
    # sequences without 'then'
    ("Gate, kiosk, bench.", ["gate", "kiosk", "bench"], []),
    ("Go to the gate, go to the kiosk, stop at the bench.", ["gate", "kiosk", "bench"], []),
    ("Fountain first, statue second, car last.", ["fountain", "statue", "car"], []),
    ("Visit the slide. Visit the statue. Stop at the phone box.", ["slide", "statue", "phone box"], []),
    # 'and finally', 'last but not least', 'eventually'
    ("Go to the gate, then the kiosk, and finally the fountain.", ["gate", "kiosk", "fountain"], []),
    ("First the slide, then the bench, and last but not least the statue.", ["slide", "bench", "statue"], []),
    ("Last but not least, stop at the cabin; before that visit the water tank.", ["water tank", "cabin"], []),
    ("Eventually you should end up at the bus stop, after passing the kiosk.", ["kiosk", "bus stop"], []),
    # on the way, before reaching, once passed, until
    ("Go to the cabin and on your way pass the hay bale.", ["hay bale", "cabin"], []),
    ("Pass the statue before reaching the fountain.", ["statue", "fountain"], []),
    ("Before reaching the gate, stop briefly at the signpost.", ["signpost", "gate"], []),
    ("Once you have passed the kiosk, stop at the bench.", ["kiosk", "bench"], []),
    ("Once you've gone by the slide, head to the phone box.", ["slide", "phone box"], []),
    ("Keep going until you reach the gate.", ["gate"], []),
    ("Follow the path past the kiosk until you reach the cabin.", ["kiosk", "cabin"], []),
    ("Drive on until you see the water tank, then turn towards the hut.", ["water tank", "hut"], []),
    # alternatives: the first one named is taken, the other is neither visited nor avoided
    ("Go to the bench or the picnic table.", ["bench"], []),
    ("Stop at either the kiosk or the phone booth, then go to the gate.", ["kiosk", "gate"], []),
    # plural and counted mentions are one landmark each
    ("Go past both benches and stop at the fountain.", ["benches", "fountain"], []),
    ("Pass the two hay bales, then the cabin.", ["two hay bales", "cabin"], []),
    ("Go round all the hay bales and then to the gate.", ["hay bales", "gate"], []),
    ("Drive between the trees to the kiosk.", ["trees", "kiosk"], []),
    # negation scope: to its clause or to the next comma
    ("Avoid the fountain, go to the statue.", ["statue"], ["fountain"]),
    ("Go to the kiosk but not past the statue, and then to the gate.", ["kiosk", "gate"], ["statue"]),
    ("Don't go near the hay bales; go to the cabin and then the water tank.", ["cabin", "water tank"],
     ["hay bales"]),
    ("Go to the bench without passing the fountain.", ["bench"], ["fountain"]),
    ("Head to the gate rather than the kiosk.", ["gate"], ["kiosk"]),
    ("Never go past the slide. Stop at the bench.", ["bench"], ["slide"]),
    ("Don't stop at the statue; drive past it to the car.", ["statue", "car"], []),
    ("Go to the car and don't stop at the statue.", ["car"], ["statue"]),
    # start and goal the same landmark
    ("Start at the cabin, go around the hay bale and come back to the cabin.", ["cabin", "hay bale", "cabin"], []),
    ("Leave from the gate, visit the kiosk, and end at the gate.", ["gate", "kiosk", "gate"], []),
    # order by reference, combined
    ("The bench after the statue, and the kiosk after the bench.", ["statue", "bench", "kiosk"], []),
    ("Go to the car, having first stopped at the phone box.", ["phone box", "car"], []),
    ("Before the statue, visit the fountain; after the statue, the kiosk.", ["fountain", "statue", "kiosk"], []),
    ("Go to the cabin; the hay bale comes before it.", ["hay bale", "cabin"], []),
    # a second batch, written before the parser was changed for it (34 of 38 right on the first try)
    ("Could you nip over to the water feature and then wander to the sculpture?", ["water feature", "sculpture"], []),
    ("Your first stop is the guidepost, your second the bale of hay, and you finish at the cistern.",
     ["guidepost", "bale of hay", "cistern"], []),
    ("I want you at the shed eventually, but swing by the straw bale on the way.", ["straw bale", "shed"], []),
    ("ok robot: kiosk. then fountain. then bus stop. done.", ["kiosk", "fountain", "bus stop"], []),
    ("From the archway head to the PV panel, keeping away from the hay bales.", ["archway", "pv panel"],
     ["hay bales"]),
    ("Go around the fountain basin, not through it, and stop at the sedan.", ["fountain basin", "sedan"], []),
    ("Please head to the telephone booth. Oh, and pass the monument on the way there.",
     ["monument", "telephone booth"], []),
    ("The picnic bench is where I'll be; come via the play slide.", ["play slide", "picnic bench"], []),
    ("make a loop around the water tower then end up back at the gate", ["water tower", "gate"], []),
    ("Take a right at the red bollard, keep going straight and stop when you get to the cabin.",
     ["red bollard", "cabin"], []),
    ("After you pass the stall, keep left, and after about 30 metres stop at the picnic table.",
     ["stall", "picnic table"], []),
    ("Visit three things: the slide, the statue, and the kiosk.", ["slide", "statue", "kiosk"], []),
    ("Go to the bench near the hedge rather than the one near the fountain.", ["bench near the hedge"],
     ["bench near the fountain"]),
    ("Without going past the bus shelter, drive to the fountain.", ["fountain"], ["bus shelter"]),
    ("Go to the gateway, then, skipping the signpost, head straight for the hut.", ["gateway", "hut"],
     ["signpost"]),
    ("Stop at the large solar panel, the one closest to the gate.", ["large solar panel closest to the gate"], []),
    ("Head to the blue car that's parked by the kiosk.", ["blue car parked by the kiosk"], []),
    ("Please go first to the statue and only then to the fountain.", ["statue", "fountain"], []),
    ("The fountain comes last. Start with the kiosk and then the slide.", ["kiosk", "slide", "fountain"], []),
    ("Right, so, head past the booth, hang a left at the fountain, and park next to the car.",
     ["booth", "fountain", "car"], []),
    ("Drive to the hut; when you get there, turn around and go back to the gate.", ["hut", "gate"], []),
    ("Go up to the signpost, then continue along the gravel path to the hay bale.", ["signpost", "hay bale"], []),
    ("STOP AT THE KIOSK AFTER PASSING THE STATUE", ["statue", "kiosk"], []),
    ("before you go to the cabin check the water tank", ["water tank", "cabin"], []),
    ("i'd like u to go 2 the slide n then the phone box thx", ["slide", "phone box"], []),
    ("Go to the statue. Then the fountain. Actually no, skip the fountain and go to the kiosk.",
     ["statue", "kiosk"], ["fountain"]),
    ("Drive past the first bench, turn left at the second one, and stop at the gate.",
     ["first bench", "second bench", "gate"], []),
    ("On the way to the bus stop you'll pass the slide and the kiosk.", ["slide", "kiosk", "bus stop"], []),
    ("The kiosk, then the fountain, but before both of those the gate.", ["gate", "kiosk", "fountain"], []),
    ("Head over to whichever bench is nearest to the slide.", ["bench nearest to the slide"], []),
    ("Go down the road until the signpost, then take the trail to the cabin.", ["signpost", "cabin"], []),
    ("Go to the fence by the water tank and wait.", ["fence by the water tank"], []),
    ("Pass by the rock, the bush and the container before stopping at the cabin.",
     ["rock", "bush", "container", "cabin"], []),
    ("Once the gate is behind you, look for the statue and stop there.", ["gate", "statue"], []),
    ("Steer clear of the trash can and the light pole, and head for the bus stop.", ["bus stop"],
     ["trash can", "light pole"]),
    ("Go to the booth – the green one – and then to the fountain.", ["green booth", "fountain"], []),
    ("Finish at the kiosk after visiting the statue and, before that, the slide.", ["slide", "statue", "kiosk"], []),
    ("Go to the gate and then either the kiosk or the fountain.", ["gate", "kiosk"], []),
    # a third batch, written the same way (35 of 36 right on the first try; the miss, a condition 'unless it is
    # closed', was left out as ambiguous)
    ("Head out from the cabin, loop round the water tank and come home to the cabin.",
     ["cabin", "water tank", "cabin"], []),
    ("The gate first please, and after that the solar panel; the signpost is the last one.",
     ["gate", "solar panel", "signpost"], []),
    ("Take me to the phone booth, passing the fountain on your left.", ["fountain", "phone booth"], []),
    ("Could you go and look at the statue, then come back to the bus stop?", ["statue", "bus stop"], []),
    ("Go to the kiosk opposite the fountain and wait there.", ["kiosk opposite the fountain"], []),
    ("Navigate to the slide, but keep well away from the picnic tables while doing so.", ["slide"],
     ["picnic tables"]),
    ("Stop next to the hay bale that is closest to the fence.", ["hay bale closest to the fence"], []),
    ("When you get to the gate, head left towards the hut and stop beside it.", ["gate", "hut"], []),
    ("First the straw bale. After that, the water tower. Finally the wooden hut.",
     ["straw bale", "water tower", "wooden hut"], []),
    ("Go past the kiosk and the statue, in that order, to the fountain.", ["kiosk", "statue", "fountain"], []),
    ("Go to the fountain via the statue and the kiosk.", ["statue", "kiosk", "fountain"], []),
    ("You'll want to end up at the car. Pass the bus stop on the way.", ["bus stop", "car"], []),
    ("I need you to visit the signpost, and then, once you're done there, the gate.", ["signpost", "gate"], []),
    ("Avoid the water tank at all costs and get to the cabin by passing the hay bale.", ["hay bale", "cabin"],
     ["water tank"]),
    ("Head to the gray statue, after that the white kiosk, and stop by the red car.",
     ["gray statue", "white kiosk", "red car"], []),
    ("Pass the bench twice? No, just pass the bench once and stop at the slide.", ["bench", "slide"], []),
    ("Go round the back of the cabin and then to the solar panel.", ["cabin", "solar panel"], []),
    ("Go to the spot where the kiosk is, then the fountain.", ["kiosk", "fountain"], []),
    ("The robot should stop at the picnic table. It should pass the slide first.", ["slide", "picnic table"], []),
    ("Visit the sign board after you've been to the gateway.", ["gateway", "sign board"], []),
    ("Go by the bush, then past the rock, then to the bench.", ["bush", "rock", "bench"], []),
    ("Drive toward the cistern; don't go anywhere near the round bale.", ["cistern"], ["round bale"]),
    ("Get to the statue without touching the fountain or the kiosk.", ["statue"], ["fountain", "kiosk"]),
    ("From the bus stop to the phone box, then on to the fountain.", ["bus stop", "phone box", "fountain"], []),
    ("Stop when you reach the third bench.", ["third bench"], []),
    ("Go to the car. Before you get to the car, though, pass the statue.", ["statue", "car"], []),
    ("kiosk then fountain then gate", ["kiosk", "fountain", "gate"], []),
    ("Pass the signpost and go on to the hut, where you stop.", ["signpost", "hut"], []),
    ("Head to the shed, the one next to the water tank, after going around the hay bale.",
     ["hay bale", "shed next to the water tank"], []),
    ("Start by the gate. Drive to the signpost. End at the cabin.", ["gate", "signpost", "cabin"], []),
    ("Go along the footpath to the slide, then cut across the lawn to the statue.", ["slide", "statue"], []),
    ("Make your way over to the booth and, once there, go on to the bus shelter.", ["booth", "bus shelter"], []),
    ("Visit the fountain, and the statue after it.", ["fountain", "statue"], []),
    ("Go to the statue after the fountain, then the kiosk.", ["fountain", "statue", "kiosk"], []),
    ("Reach the slide, but only after you have passed the bench and the fountain.",
     ["bench", "fountain", "slide"], []),
    # a fourth, harder batch (15 of 20 right on the first try: 'the latter / the former' after 'there's',
    # labelled steps 'start - X; end - Y', "don't pass X before Y" as an order and "you can't miss it" were added;
    # "it's huge" is kept as the size it describes; one ambiguous sentence was left out)
    ("There's a kiosk and a fountain; go to the latter first, then the former.", ["fountain", "kiosk"], []),
    ("Go to the statue. From there, head to whatever is next to it, the bench.", ["statue", "bench"], []),
    ("Drive up to the hut and around it, then back down to the gate.", ["hut", "gate"], []),
    ("Visit the bench, the statue and the kiosk, but not necessarily in that order.",
     ["bench", "statue", "kiosk"], []),
    ("Pass to the left of the fountain and stop at the car.", ["fountain", "car"], []),
    ("Head for the big water tank, not the small one.", ["big water tank"], ["small water tank"]),
    ("Your route: start - gate; middle - signpost; end - hut.", ["gate", "signpost", "hut"], []),
    ("Go to the sculpture, you can't miss it, it's huge, and then the guidepost.",
     ["huge sculpture", "guidepost"], []),
    ("Can you first check the bus shelter and afterwards the telephone box?", ["bus shelter", "telephone box"], []),
    ("Bring the robot to the bench near the bin.", ["bench near the bin"], []),
    ("Proceed past the PV panel and halt beside the cistern.", ["pv panel", "cistern"], []),
    ("Move to the round bale then the straw bale then stop at the shed please", ["round bale", "straw bale", "shed"],
     []),
    ("Hit the fountain, the slide, and the kiosk in reverse order.", ["kiosk", "slide", "fountain"], []),
    ("On the way back from the gate, stop by the signpost.", ["gate", "signpost"], []),
    ("Stay on the paved path, go past the statue, and stop at the fountain.", ["statue", "fountain"], []),
    ("Don't go past the kiosk before you've visited the fountain.", ["fountain", "kiosk"], []),
    ("Stop at the second kiosk on the left.", ["second kiosk"], []),
    ("The bench, the one with the red paint, is where you stop.", ["bench with the red paint"], []),
    ("After the kiosk comes the statue, and after the statue comes the car.", ["kiosk", "statue", "car"], []),
    # a fifth batch (28 of 30 right on the first try: ', which you'll find right after the gate' now puts the gate on
    # the way, and 'then the one by the fence' after 'the bench under the tree' is another bench)
    ("Alright, here's what I need: hop over to the water tank, then wander down to the round bale.",
     ["water tank", "round bale"], []),
    ("Take the gravel track to the shed and park beside it.", ["shed"], []),
    ("Could you swing past the solar array on your way to the gate?", ["solar array", "gate"], []),
    ("Go past the hut - not the wooden one, the small one - and stop at the signpost.", ["small hut", "signpost"],
     ["wooden hut"]),
    ("Stop at the red bollard, which you'll find right after the gate.", ["gate", "red bollard"], []),
    ("First go to the bale of hay. When you're there, turn right and head for the cistern.",
     ["bale of hay", "cistern"], []),
    ("Drive towards the barrier, turn left just before it, and stop by the container.", ["barrier", "container"],
     []),
    ("No need to visit the kiosk; just go to the fountain.", ["fountain"], ["kiosk"]),
    ("Go to the telephone box and then come back here.", ["telephone box"], []),
    ("The gate is where we start. From there, drive to the bus stop and then to the statue.",
     ["gate", "bus stop", "statue"], []),
    ("Take a look at the monument, then the sculpture, then head home to the car.",
     ["monument", "sculpture", "car"], []),
    ("Pass the picnic table on your right and the slide on your left, then stop at the fountain.",
     ["picnic table", "slide", "fountain"], []),
    ("Go through the archway and keep going until the statue.", ["archway", "statue"], []),
    ("Stop by each of these: the kiosk, the fountain, the bench.", ["kiosk", "fountain", "bench"], []),
    ("head 2 the booth b4 the fountain", ["booth", "fountain"], []),
    ("At the signpost, turn left; at the hay bale, turn right; stop at the cabin.", ["signpost", "hay bale", "cabin"],
     []),
    ("Visit the slide but skip the statue, then finish at the bus stop.", ["slide", "bus stop"], ["statue"]),
    ("Make sure you pass the fountain before you get to the kiosk, and stop there.", ["fountain", "kiosk"], []),
    ("Drive up to the car parked next to the kiosk.", ["car parked next to the kiosk"], []),
    ("Go to the bench under the tree, then the one by the fence.", ["bench under the tree", "bench by the fence"], []),
    ("You're heading for the gateway eventually; go past the guidepost first.", ["guidepost", "gateway"], []),
    ("I'd like to end up at the kiosk, having passed both the statue and the fountain.",
     ["statue", "fountain", "kiosk"], []),
    ("Circle the fountain, then make a beeline for the phone booth.", ["fountain", "phone booth"], []),
    ("Get to the cabin, going around the water tank rather than past it.", ["water tank", "cabin"], []),
    ("Go left at the statue and right at the kiosk, finishing at the slide.", ["statue", "kiosk", "slide"], []),
    ("Just the fountain please.", ["fountain"], []),
    ("The slide, and then, if you can, the picnic table.", ["slide", "picnic table"], []),
    ("Go to the shelter. Wait, no, go to the kiosk first, then the shelter.", ["kiosk", "shelter"], []),
    ("Can you reach the signpost without crossing the meadow?", ["signpost"], []),
    ("Go past the first hay bale and stop at the second.", ["first hay bale", "second hay bale"], []),
    # a sixth batch (23 of 28 right on the first try: 'the starting point is X', 'take a break there', "it's just
    # behind X", 'just short of X' were added; 'go towards X but turn off before it' was left out as ambiguous)
    ("Destination: the phone booth. Via: the statue.", ["statue", "phone booth"], []),
    ("My car's the destination, but go via the fountain and the slide.", ["fountain", "slide", "car"], []),
    ("We're going to finish at the water tower, and we'll pass the hut and the gate along the way.",
     ["hut", "gate", "water tower"], []),
    ("The end point is the signpost; the starting point is the gate.", ["gate", "signpost"], []),
    ("Keep off the grass, stay on the trail and stop at the straw bale.", ["straw bale"], []),
    ("Please avoid both the fountain and the statue on your way to the kiosk.", ["kiosk"], ["fountain", "statue"]),
    ("Go to the bench, but whatever you do, don't go near the slide.", ["bench"], ["slide"]),
    ("Stay well clear of the car; head to the bus stop via the kiosk.", ["kiosk", "bus stop"], ["car"]),
    ("Don't take the path past the kiosk; go round by the fountain to the gate.", ["fountain", "gate"], ["kiosk"]),
    ("Go to the gate. Don't go to the kiosk. Go to the fountain.", ["gate", "fountain"], ["kiosk"]),
    ("Pick up where you left off at the statue and continue to the slide.", ["statue", "slide"], []),
    ("Roll over to the picnic table and take a break there.", ["picnic table"], []),
    ("Head for the booth. The one with the blue roof.", ["booth with the blue roof"], []),
    ("Approach the fountain from the north side and stop at the bench.", ["fountain", "bench"], []),
    ("Cruise along the walkway to the guidepost, then cut through the field to the hut.", ["guidepost", "hut"], []),
    ("Get to the hay bale; it's just behind the shed.", ["hay bale behind the shed"], []),
    ("Drive until the road ends, then go to the gate.", ["gate"], []),
    ("From the slide, drive to the kiosk; from the kiosk, drive to the fountain.", ["slide", "kiosk", "fountain"],
     []),
    ("Go to the statue, then the fountain, then back to the statue.", ["statue", "fountain", "statue"], []),
    ("After visiting the bench near the hedge, go to the bin.", ["bench near the hedge", "bin"], []),
    ("Take the path on the left of the fountain to reach the kiosk.", ["kiosk"], []),
    ("stop at teh fountian", ["fountain"], []),
    ("GATE. THEN KIOSK. THEN SLIDE!", ["gate", "kiosk", "slide"], []),
    ("Could you go and find the bench? It's next to the big tree.", ["bench next to the big tree"], []),
    ("Go past the car and the signpost, and keep going till you hit the statue.", ["car", "signpost", "statue"], []),
    ("Drive past the cistern and stop just short of the hut.", ["cistern", "hut"], []),
    ("Pass the bench on the way out and the fountain on the way back, ending at the gate.",
     ["bench", "fountain", "gate"], []),
    # a seventh batch, in the catalogue's synonyms (24 of 26 right on the first try: 'stopping at X in between' was
    # added, and 'the bench that faces X' is now read as 'facing X' rather than dropped with the relative clause)
    ("Swing by the photovoltaic panel and end at the portal.", ["photovoltaic panel", "portal"], []),
    ("go to the parked vehicle, then the waiting shelter, then the children's slide",
     ["parked vehicle", "waiting shelter", "children's slide"], []),
    ("The figure on a pedestal is the goal. Get there by way of the outdoor table.",
     ["outdoor table", "figure on a pedestal"], []),
    ("Head toward the red traffic post and then over to the direction sign.", ["red traffic post", "direction sign"],
     []),
    ("I want to see the solar collector, but only after the storage tank.", ["storage tank", "solar collector"], []),
    ("Steer around the bale of hay and park next to the wooden table.", ["bale of hay", "wooden table"], []),
    ("Visit the automobile. Skip the sign board. End at the fountain basin.", ["automobile", "fountain basin"],
     ["sign board"]),
    ("Ok so the plan: sedan, then stall, then we're done at the play slide.", ["sedan", "stall", "play slide"], []),
    ("Please make your way to the telephone booth without going past the monument.", ["telephone booth"],
     ["monument"]),
    ("Quick one - cistern then hut.", ["cistern", "hut"], []),
    ("Roll past the archway, keep the water feature on your right, and stop at the snack kiosk.",
     ["archway", "water feature", "snack kiosk"], []),
    ("Drive to the PV panel near the fence, then to the gateway.", ["pv panel near the fence", "gateway"], []),
    ("Go to the tallest statue.", ["tallest statue"], []),
    ("Start from the wooden hut, go by the straw bales and finish up at the gate.",
     ["wooden hut", "straw bales", "gate"], []),
    ("The robot needs to get to the green kiosk; it must not pass the yellow one.", ["green kiosk"],
     ["yellow kiosk"]),
    ("Get to the bench. Then, on your way to the fountain, stop by the sculpture.",
     ["bench", "sculpture", "fountain"], []),
    ("First stop: the news stand. Second stop: the bus stop. Final stop: the car.",
     ["news stand", "bus stop", "car"], []),
    ("Head over to the slide but steer clear of the sandpit and the picnic tables.", ["slide"],
     ["sandpit", "picnic tables"]),
    ("Drive towards the silver car and stop when you're next to it.", ["silver car"], []),
    ("Drive to the hay bale, turn round, and come back to the signpost you passed.", ["hay bale", "signpost"], []),
    ("Could we go from the shelter to the phone box, stopping at the fountain in between?",
     ["shelter", "fountain", "phone box"], []),
    ("After the kiosk, but before the statue, pass the fountain.", ["kiosk", "fountain", "statue"], []),
    ("Make for the cabin; en route, pass the round bale and the cistern.", ["round bale", "cistern", "cabin"], []),
    ("Go to the bench that faces the fountain.", ["bench facing the fountain"], []),
    ("Head to the gate on the far side of the field.", ["gate on the far side of the field"], []),
    ("Your task: reach the kiosk. Constraint: avoid the statue.", ["kiosk"], ["statue"]),
    # an eighth batch, on what a negation governs (10 of 16 right on the first try: a bare word under a negation
    # ("don't rush", 'not too fast') is no landmark, 'not far from' is a relation, 'no further than X' a goal, and
    # "don't bother with X" avoids X)
    ("Stop at the bench not far from the fountain.", ["bench not far from the fountain"], []),
    ("Don't forget to pass the statue on your way to the kiosk.", ["statue", "kiosk"], []),
    ("Never mind the fountain, just go to the slide.", ["slide"], ["fountain"]),
    ("Go to the kiosk, and don't rush.", ["kiosk"], []),
    ("Go no further than the gate.", ["gate"], []),
    ("Head to the cabin, making sure not to touch the hay bales.", ["cabin"], ["hay bales"]),
    ("Go to the statue; under no circumstances go near the fountain.", ["statue"], ["fountain"]),
    ("Pass the signpost but not the gate, and stop at the hut.", ["signpost", "hut"], ["gate"]),
    ("Don't bother with the kiosk, head straight to the bus stop.", ["bus stop"], ["kiosk"]),
    ("Go to the water tank, not the one by the cabin but the one by the gate.", ["water tank by the gate"],
     ["water tank by the cabin"]),
    ("Avoid the muddy area near the hay bale and go to the shed.", ["shed"], ["muddy area near the hay bale"]),
    ("You shouldn't go past the statue. Go to the kiosk instead.", ["kiosk"], ["statue"]),
    ("Take any route except the one past the fountain to get to the slide.", ["slide"], ["fountain"]),
    ("Drive to the gate, it doesn't matter which way.", ["gate"], []),
    ("Go to the car, not too fast please.", ["car"], []),
    ("The kiosk is closed today, so go to the fountain.", ["fountain"], ["kiosk"]),
    # a ninth batch of long chatty instructions (13 of 16 right on the first try: a word before 'you' is a verb
    # ('sorry to bother you'), "there's X? Go there." goes to X; 'my bag at the water tank' is kept like any
    # object the catalogue does not name, with its relation)
    ("Hi there! So what I'd like is for you to start off by the bus shelter. From there, work your way over to the "
     "fountain, and once you're done with that, finish up next to the phone booth. Thanks!",
     ["bus shelter", "fountain", "phone booth"], []),
    ("Okay, listen carefully. The kiosk is off limits today. Go past the statue, then the slide, and wait by the "
     "picnic table.", ["statue", "slide", "picnic table"], ["kiosk"]),
    ("We're doing a little tour: the gate first, the signpost after it, and the cabin to finish.",
     ["gate", "signpost", "cabin"], []),
    # a thing left somewhere that the robot is sent to fetch keeps its place as qualifier (prompt.yaml's convention)
    ("Right, robot. I left my bag at the water tank. Go get it, but on the way, check the hay bale.",
     ["hay bale", "bag at the water tank"], []),
    ("It would be great if you could go by the statue and then the fountain, and stop at the car when you're done.",
     ["statue", "fountain", "car"], []),
    ("Sorry to bother you, could you go to the slide? Oh, and avoid the benches please.", ["slide"], ["benches"]),
    ("Head out towards the solar panels, loop around them, then return to the gate where you started.",
     ["solar panels", "gate"], []),
    ("The goal today is the picnic table. Along the way, you'll pass the kiosk and the statue, in that order.",
     ["kiosk", "statue", "picnic table"], []),
    ("So, um, there's a bench near the fountain? Go there. Then the kiosk.", ["bench near the fountain", "kiosk"],
     []),
    ("Please take the long way: past the cistern, round the straw bale, and up to the hut.",
     ["cistern", "straw bale", "hut"], []),
    ("Drive down to the sign, then follow the road past the car to the gate.", ["sign", "car", "gate"], []),
    ("i think the best route is gate -> kiosk -> fountain but skip the statue", ["gate", "kiosk", "fountain"],
     ["statue"]),
    ("Go to the fountain. Once you're at the fountain, head to the statue. Once at the statue, stop.",
     ["fountain", "statue"], []),
    ("Visit the hut and the cabin, but the cabin first.", ["cabin", "hut"], []),
    ("First, the water tower; next, the gate; finally, the red bollard.", ["water tower", "gate", "red bollard"], []),
    ("You'll begin near the phone booth; your job is to reach the slide while keeping away from the fountain.",
     ["phone booth", "slide"], ["fountain"]),
    # a tenth batch, on order given by position words (7 of 14 right on the first try: 'before you do', 'earlier',
    # 'between them', 'X comes after Y', 'your last stop is', 'the fountain last, the statue first, the kiosk in
    # between', and 'once you have passed X and then Y' as one clause were added)
    ("Go to the kiosk, but before you do, visit the statue.", ["statue", "kiosk"], []),
    ("Before heading to the slide, stop at the bench, and before that, the fountain.",
     ["fountain", "bench", "slide"], []),
    ("Go to the gate only once you've been to both the hut and the water tank.", ["hut", "water tank", "gate"], []),
    ("The statue comes after the kiosk, and the fountain comes after the statue.", ["kiosk", "statue", "fountain"],
     []),
    ("End at the car, start at the bus stop, and in between visit the kiosk.", ["bus stop", "kiosk", "car"], []),
    ("Your last stop is the slide; your first is the fountain; the statue is in the middle.",
     ["fountain", "statue", "slide"], []),
    ("Visit the bench second and the kiosk first.", ["kiosk", "bench"], []),
    ("Go to the hut, then to the gate, but visit the signpost between them.", ["hut", "signpost", "gate"], []),
    ("Go past the fountain, then past the statue, and finally, after all that, stop at the kiosk.",
     ["fountain", "statue", "kiosk"], []),
    ("Stop at the car once you have gone past the fountain and then the slide.", ["fountain", "slide", "car"], []),
    ("Prior to reaching the cabin, pass the hay bale.", ["hay bale", "cabin"], []),
    ("Drive to the statue. Earlier, pass by the kiosk.", ["kiosk", "statue"], []),
    ("The order is: fountain, bench, gate.", ["fountain", "bench", "gate"], []),
    ("Do the fountain last, the statue first, and the kiosk in between.", ["statue", "kiosk", "fountain"], []),
    ("Head over to the statue in the middle of the square, then the fountain.",
     ["statue in the middle of the square", "fountain"], []),
    # an eleventh batch (13 of 16 right on the first try: ', next to the container' after a landmark describes it;
    # 'grab a snack' (a catalogue word alone) and a 'the one under the tree' that should replace a qualifier are
    # still misread and left out)
    ("Park the robot by the fence, next to the container.", ["fence next to the container"], []),
    ("Drive up to the shed and turn around; come back past the hay bale and stop at the gate.",
     ["shed", "hay bale", "gate"], []),
    ("Go to the fountain, or, if it's easier, the statue.", ["fountain"], []),
    ("Could you check on the solar panels near the cabin and report back at the gate?",
     ["solar panels near the cabin", "gate"], []),
    ("Pass the trash can on your way to the phone booth, then wait at the bus shelter.",
     ["trash can", "phone booth", "bus shelter"], []),
    ("Starting from the cabin, visit the round bale, the straw bale, and the cistern in that order.",
     ["cabin", "round bale", "straw bale", "cistern"], []),
    ("Go left around the fountain, not right.", ["fountain"], []),
    ("Follow the fence until you reach the gate, then turn towards the hut.", ["fence", "gate", "hut"], []),
    ("Drive halfway to the kiosk, then turn back to the statue.", ["kiosk", "statue"], []),
    ("First pass the signpost, next the bus stop, and then you're at the fountain - that's where you stop.",
     ["signpost", "bus stop", "fountain"], []),
    ("Visit each bench.", ["bench"], []),
    ("The water tank is behind the cabin; go there.", ["water tank behind the cabin"], []),
    ("Go to the car - the blue one, not the red one - and stop.", ["blue car"], ["red car"]),
    ("Head toward the slide and wait for me near it.", ["slide"], []),
    # a twelfth batch (16 of 16 right on the first try)
    ("statue > fountain > kiosk", ["statue", "fountain", "kiosk"], []),
    ("Booth first. Then slide. Bus stop last.", ["booth", "slide", "bus stop"], []),
    ("The cistern is your target; pass the hay bale and the fence on the way, avoiding the shed.",
     ["hay bale", "fence", "cistern"], ["shed"]),
    ("Make your way to the monumnet, then to the telephon box.", ["monument", "telephone box"], []),
    ("Go to the kiosk next to the bus stop, not the one next to the fountain.", ["kiosk next to the bus stop"],
     ["kiosk next to the fountain"]),
    ("Once you pass the guidepost, look out for the water tank, and stop at it.", ["guidepost", "water tank"], []),
    ("Drive down the track, passing the solar panel on your left, to the wooden cabin.",
     ["solar panel", "wooden cabin"], []),
    ("Reach the picnic table without crossing the road and without going near the car.", ["picnic table"], ["car"]),
    ("Visit the fountain. Then visit the statue. Then, finally, visit the slide.",
     ["fountain", "statue", "slide"], []),
    ("I'll meet you at the gate. Come by way of the signpost, but keep away from the hay bales.",
     ["signpost", "gate"], ["hay bales"]),
    ("Start at the bench near the kiosk and end at the bench near the fountain.",
     ["bench near the kiosk", "bench near the fountain"], []),
    ("Pass between the statue and the fountain, then stop at the phone booth.",
     ["statue", "fountain", "phone booth"], []),
    ("hay bale then water tank then gate pls", ["hay bale", "water tank", "gate"], []),
    ("Go round the back of the shed, then straight on to the storage tank.", ["shed", "storage tank"], []),
    ("Head for the white archway; once through it, carry on to the red bollard.", ["white archway", "red bollard"],
     []),
    ("After the gate, and before the cabin, visit the signpost.", ["gate", "signpost", "cabin"], []),
])
def test_general_constructions(parser, instruction, landmarks, avoid):
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, stay_on", [
    ("Follow the dirt trail to the barn.", ["barn"], ["dirt trail"]),
    ("Stay on the paved path until you reach the well, then go to the barn.", ["well", "barn"], ["paved path"]),
    ("Cross the lawn to the bench.", ["bench"], ["lawn"]),
    ("Take the path through the trees to the cabin.", ["cabin"], ["path through the trees"]),
    ("Keep off the grass and go along the gravel path to the gate.", ["gate"], ["gravel path"]),
    ("Go to the gate near the road.", ["gate near the road"], []),
    ("Join the footpath at the kiosk, follow the footpath to the slide.", ["kiosk", "slide"], ["footpath"]),
    ("Take the gravel track past the hut, leave the track and cross the field to the gate.", ["hut", "gate"],
     ["gravel track", "field"]),
    # new sentences, all right on the first try
    ("Follow the dirt road past the round bale to the cistern.", ["round bale", "cistern"], ["dirt road"]),
    ("Stick to the footpath until the signpost, then cut across the meadow to the hut.", ["signpost", "hut"],
     ["footpath", "meadow"]),
    ("Go along the hedge to the gate.", ["hedge", "gate"], []),
    ("Drive on the gravel, not the grass, to the water tank.", ["water tank"], ["gravel"]),
    ("Take the track that leads past the straw bale and stop at the shed.", ["straw bale", "shed"], ["track"]),
    ("Head down the lane to the red bollard and stay on the tarmac.", ["red bollard"], ["lane", "tarmac"]),
    ("Cross the field, pass the solar panel, and follow the trail to the cabin.", ["solar panel", "cabin"],
     ["field", "trail"]),
    ("Use the sidewalk to get to the kiosk.", ["kiosk"], ["sidewalk"]),
    ("Keep to the path by the fountain and stop at the statue.", ["statue"], ["path by the fountain"]),
    ("Go through the woods to the water tower.", ["water tower"], ["woods"]),
])
def test_route_surfaces_are_not_landmarks(parser, instruction, landmarks, stay_on):
    reading = parser.parse(instruction)
    assert reading.phrases == landmarks
    assert list(reading.stay_on) == stay_on


def test_qualifier_is_split_from_the_name(parser):
    reading = parser.parse("Wait at the bench near the statue, then the bale of hay by the shed.")
    assert reading.landmarks == (Landmark("bench", "near the statue"), Landmark("bale of hay", "by the shed"))
    assert reading.phrases == ["bench near the statue", "bale of hay by the shed"]


def test_real_words_are_not_corrected_into_catalogue_words(parser):
    assert parser.extract("Stop at the stack of tyres by the tall pine.") == ["stack of tyres by the tall pine"]


def test_an_english_word_alone_in_a_landmarks_place_is_a_typo(parser):
    assert parser.extract("Go to the bench and the slid.") == ["bench", "slide"]  # 'slid' is English, not a place
    assert parser.extract("Pass the rocks, then the ledges by the shed.") == ["rocks", "ledges by the shed"]
    assert parser.extract("Drive past the slid bench.") == ["slid bench"]  # not alone: left as written


def test_detail_json_round_trips(parser):
    reading = parser.parse("Along the dirt trail, go past the hut to the gate, avoiding the red post.")
    data = reading.to_json()
    assert data == {"landmarks": [{"name": "hut", "qualifier": ""}, {"name": "gate", "qualifier": ""}],
                    "avoid": [{"name": "red post", "qualifier": ""}], "stay_on": ["dirt trail"]}
    assert InstructionParse.from_json(json.loads(json.dumps(data))) == reading


def test_cli_detail_prints_the_whole_reading(capsys, monkeypatch):
    assert main(["landmarks", "Go to the gate, avoiding the kiosk.", "--detail"]) == 0
    assert json.loads(capsys.readouterr().out) == {"landmarks": [{"name": "gate", "qualifier": ""}],
                                                   "avoid": [{"name": "kiosk", "qualifier": ""}], "stay_on": []}
    import io

    monkeypatch.setattr("sys.stdin", io.StringIO("go to the gate, not the kiosk\nturn left\n"))
    assert main(["landmarks", "--detail"]) == 2  # the second line names no landmark
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert lines[0]["avoid"] == [{"name": "kiosk", "qualifier": ""}] and lines[1]["landmarks"] == []


def test_people_set_is_big_varied_labelled_and_split_by_its_seeded_draw():
    examples = load_instruction_set(name="people")
    assert len(examples) >= 300
    held = {ex.id for ex in examples if ex.split == "heldout"}
    assert len(held) == len(examples) // 2 and held == heldout_by_draw([ex.id for ex in examples], 13)
    assert sum(bool(ex.avoid) for ex in examples) >= 50 and sum(bool(ex.stay_on) for ex in examples) >= 30
    words = " ".join(" ".join(ex.landmarks) for ex in examples)
    for kind in ("structured", "unstructured"):  # both park kinds, names and synonyms
        only_here = [t for t in landmark_types_for(kind) if t.kinds == (kind,)]
        assert all(any(n.lower() in words for n in (t.name, *t.synonyms)) for t in only_here)
    for synonym in ("photovoltaic panel", "telephone box", "bale of hay", "cistern", "sculpture", "guidepost"):
        assert synonym in words
    assert all(ex.landmarks and all(p == p.lower() for p in ex.landmarks) for ex in examples)


def test_people_set_refuses_a_tampered_split(tmp_path):
    raw = json.loads((load_instruction_set.__globals__["importlib"].resources.files("kiterunner") / "language"
                      / "instructions_people.json").read_text("utf-8"))
    first = raw["instructions"][0]
    first["split"] = "dev" if first["split"] == "heldout" else "heldout"
    bad = tmp_path / "people.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(KiterunnerError, match="against the draw with seed 13"):
        load_instruction_set(bad)


def _write_set(path, entries, **top) -> None:
    path.write_text(json.dumps({**top, "instructions": entries}))


def test_a_set_may_declare_itself_all_held_out(tmp_path):
    entries = [{"id": k, "split": "heldout", "instruction": f"Go to the gate number {k}.", "landmarks": ["gate"]}
               for k in range(1, 7)]
    fresh = tmp_path / "fresh.json"
    _write_set(fresh, entries, split_seed=5)
    with pytest.raises(KiterunnerError, match="against the draw with seed 5"):  # a seeded draw holds out half
        load_instruction_set(fresh)
    _write_set(fresh, [*entries[:-1], {k: v for k, v in entries[-1].items() if k != "split"}], all_heldout=True)
    assert {ex.split for ex in load_instruction_set(fresh)} == {"heldout"}
    _write_set(fresh, [*entries[:-1], {**entries[-1], "split": "dev"}], all_heldout=True)
    with pytest.raises(KiterunnerError, match="entry 6 is in split 'dev', against its \"all_heldout\""):
        load_instruction_set(fresh)
    _write_set(fresh, entries, all_heldout="yes")
    with pytest.raises(KiterunnerError, match="all_heldout"):
        load_instruction_set(fresh)


def test_a_set_may_declare_itself_all_tuned_on(tmp_path):
    entries = [{"id": k, "instruction": f"Go to the gate number {k}.", "landmarks": ["gate"]} for k in range(1, 5)]
    tuning = tmp_path / "tuning.json"
    _write_set(tuning, entries, all_dev=True)
    assert {ex.split for ex in load_instruction_set(tuning)} == {"dev"}
    _write_set(tuning, [*entries[:-1], {**entries[-1], "split": "heldout"}], all_dev=True)
    with pytest.raises(KiterunnerError, match="entry 4 is in split 'heldout', against its \"all_dev\""):
        load_instruction_set(tuning)
    _write_set(tuning, entries, all_dev=True, all_heldout=True)
    with pytest.raises(KiterunnerError, match="cannot both be true"):
        load_instruction_set(tuning)
    _write_set(tuning, entries, all_dev=1)
    with pytest.raises(KiterunnerError, match="all_dev"):
        load_instruction_set(tuning)


def test_tuning_set_is_big_varied_new_and_tuned_on():
    examples = load_instruction_set(name="tuning")
    assert len(examples) >= 300 and {ex.split for ex in examples} == {"dev"}
    assert sum(bool(ex.avoid) for ex in examples) >= 50 and sum(bool(ex.stay_on) for ex in examples) >= 25
    words = " ".join(" ".join(ex.landmarks) for ex in examples)
    for kind in ("structured", "unstructured"):  # every landmark type of both park kinds, by a name or synonym
        assert all(any(n.lower() in words for n in (t.name, *t.synonyms)) for t in landmark_types_for(kind))
    # a landmark visited again after another counts again
    assert any(len(set(ex.landmarks)) < len(ex.landmarks) for ex in examples)
    older = {ex.instruction for name in ("project", "people") for ex in load_instruction_set(name=name)}
    assert not older & {ex.instruction for ex in examples}


def _language_benchmark():
    spec = importlib.util.spec_from_file_location("language_benchmark",
                                                  Path(__file__).parents[1] / "benchmarks" / "language.py")
    benchmark = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(benchmark)
    return benchmark


@pytest.mark.parametrize("name, size", [("fresh2", 300), ("fresh3", 300), ("fresh4", 300), ("fresh5", 294),
                                        ("fresh6", 300), ("fresh7", 295), ("fresh8", 299)])
def test_later_fresh_sets_are_big_held_out_and_new(name, size):
    """Only their size, split and labels' coverage are checked here: the parser is never run on them in the tests."""
    examples = load_instruction_set(name=name)
    assert len(examples) >= size and {ex.split for ex in examples} == {"heldout"}
    assert sum(bool(ex.avoid) for ex in examples) >= 30 and sum(bool(ex.stay_on) for ex in examples) >= 20
    words = " ".join(" ".join(ex.landmarks) for ex in examples)
    for kind in ("structured", "unstructured"):
        assert all(any(n.lower() in words for n in (t.name, *t.synonyms)) for t in landmark_types_for(kind))
    tuned_on = {ex.instruction.lower() for name in ("project", "people", "tuning")
                for ex in load_instruction_set(name=name)}
    assert not tuned_on & {ex.instruction.lower() for ex in examples}


def test_place_filter_judges_unknown_english_names_and_never_drops_every_landmark():
    """The offline backend's learned part judges only landmarks that name no park object the parser knows and are
    English (a misspelt name is the speller's), drops those it finds unlikely places, never all of a parse's."""
    from kiterunner.language.place_filter import (FilteredExtractor, PlaceFilter, PlaceFilterConfig, UnknownWords,
                                                  fit_logistic)

    judged = UnknownWords()
    assert judged("glory") and judged("number 9") and judged("tennis court") and judged("gloves")
    assert not judged("bench") and not judged("red kiosk") and not judged("kiosque") and not judged("benches")
    x = torch.tensor([[1.0, 0.0], [0.9, 0.1], [0.0, 1.0], [0.1, 0.9]])
    w, b = fit_logistic(x, torch.tensor([1.0, 1.0, 0.0, 0.0]), 1e-3)
    p = torch.sigmoid(x @ w + b)
    assert (p[:2] > 0.5).all() and (p[2:] < 0.5).all()

    class Scripted(PlaceFilter):  # "level" is no place, anything else is
        def probability(self, names):
            return np.array([0.0 if n == "level" else 1.0 for n in names])

    filt = Scripted(PlaceFilterConfig(), np.zeros(384), 0.0)
    both = InstructionParse((Landmark("level"), Landmark("cistern")), avoid=(Landmark("gate"),))
    assert filt.apply(both) == InstructionParse((Landmark("cistern"),), avoid=(Landmark("gate"),))
    alone = InstructionParse((Landmark("level"),))
    assert filt.apply(alone) == alone
    offline = FilteredExtractor(RuleBasedExtractor(), filt)
    assert "level" not in offline.extract("Go to the cistern and check the level, then the cabin.")
    assert type(make_extractor("offline")).__name__ == "FilteredExtractor"


def test_place_filter_train_command_writes_a_filter_the_parser_can_load(tmp_path, capsys):
    from kiterunner.language.place_filter import PlaceFilter

    out = tmp_path / "pf"
    assert main(["place-filter", "train", "--out", str(out), "--exclude-tuning-ids", "5001-5398"]) in (0, None)
    assert "judged landmarks" in capsys.readouterr().out
    filt = PlaceFilter.from_pretrained(out)
    record = json.loads((out / "training.json").read_text())
    assert record["excluded_tuning_ids"] == [5001, 5398] and record["judged_landmarks"] > 20
    assert filt.probability(["tennis court"])[0] > filt.probability(["order doesn't matter"])[0]
    assert main(["place-filter", "train", "--out", str(tmp_path / "bad"), "--exclude-tuning-ids", "a-b"]) == 2
    assert "FIRST-LAST" in capsys.readouterr().err


def test_place_filter_round_trips_and_refuses_a_bad_checkpoint(tmp_path):
    from kiterunner.errors import CheckpointError
    from kiterunner.language.place_filter import PlaceFilter, PlaceFilterConfig, shipped_place_filter

    shipped = shipped_place_filter()
    assert shipped.weight.shape == (384,) and np.isfinite(shipped.weight).all()
    shipped.save_pretrained(tmp_path / "pf", {"note": "copy"})
    again = PlaceFilter.from_pretrained(tmp_path / "pf")
    assert np.array_equal(again.weight, shipped.weight) and again.bias == shipped.bias
    assert again.config == shipped.config
    with pytest.raises(ConfigError, match="threshold"):
        PlaceFilterConfig(threshold=1.5)
    with pytest.raises(CheckpointError, match="384"):
        PlaceFilter(PlaceFilterConfig(), np.zeros(10), 0.0)
    (tmp_path / "pf" / "model.safetensors").write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="corrupt"):
        PlaceFilter.from_pretrained(tmp_path / "pf")


def test_benchmark_scores_a_fresh_set_without_showing_its_failures(tmp_path, capsys):
    benchmark = _language_benchmark()
    fresh = tmp_path / "fresh.json"
    _write_set(fresh, [
        {"id": 1, "instruction": "Go to the kiosk, avoiding the fountain.", "landmarks": ["kiosk"],
         "avoid": ["fountain"]},
        {"id": 2, "instruction": "Pass the statue, then the slide.", "landmarks": ["slide", "statue"]}],  # mislabelled
        all_heldout=True)
    # the packaged later fresh sets are not scored here
    no_later = [arg for n in (2, 3, 4, 5, 6, 7, 8) for arg in (f"--fresh{n}-set", str(tmp_path / f"absent{n}.json"))]
    benchmark.main(["--fresh-set", str(fresh), "--repeats", "1", *no_later])
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("fresh held-out set (never seen while tuning)"))
    assert row.split()[7:9] == ["2", "50.0%"]
    assert "Pass the statue" not in out and "1 fresh-set failures not shown" in out
    result = json.loads(out.splitlines()[-1])
    assert (result["exact_fresh"], result["avoid_recall_fresh"], result["n_fresh"]) == (0.5, 1.0, 2)
    assert any(line.startswith("tuning set (tuned on)") for line in out.splitlines())
    assert result["n_tuning"] == len(load_instruction_set(name="tuning")) and 0 < result["exact_tuning"] <= 1
    assert result["targets_checked_on"] == ["fresh held-out set (never seen while tuning)"]
    assert result["targets_checked_on_unseen_set"] is True
    assert all(result[f"exact_fresh{n}"] is None for n in (2, 3, 4, 5, 6, 7, 8))
    assert result["meets_targets"] is False
    benchmark.main(["--fresh-set", str(fresh), "--repeats", "1", "--show-heldout-failures", *no_later])
    assert "fresh held-out set (never seen while tuning) #2: Pass the statue" in capsys.readouterr().out
    benchmark.main(["--fresh-set", str(tmp_path / "absent.json"), "--repeats", "1", *no_later])
    absent = capsys.readouterr().out
    assert "no fresh held-out set" in absent
    assert {k: json.loads(absent.splitlines()[-1])[k] for k in ("exact_fresh", "targets_checked_on_unseen_set")} == {
        "exact_fresh": None, "targets_checked_on_unseen_set": False}


def test_benchmark_checks_the_targets_on_every_fresh_set_and_hides_their_failures(tmp_path, capsys):
    benchmark = _language_benchmark()
    fresh, fresh2, fresh3 = tmp_path / "fresh.json", tmp_path / "fresh2.json", tmp_path / "fresh3.json"
    _write_set(fresh, [{"id": 1, "instruction": "Go to the kiosk.", "landmarks": ["kiosk"]}], all_heldout=True)
    _write_set(fresh2, [{"id": 1, "instruction": "Go to the gate.", "landmarks": ["gate"]},
                        {"id": 2, "instruction": "Pass the statue, then the slide.", "landmarks": ["slide"]}],
               all_heldout=True)  # the second entry is mislabelled: a failure, never shown by default
    _write_set(fresh3, [{"id": 1, "instruction": "Robot three: the shed, then the hut.", "landmarks": ["hut"]}],
               all_heldout=True)  # mislabelled too
    sets = ["--fresh-set", str(fresh), "--fresh2-set", str(fresh2), "--fresh3-set", str(fresh3),
            "--fresh4-set", str(tmp_path / "absent4.json"), "--fresh5-set", str(tmp_path / "absent5.json"),
            "--fresh6-set", str(tmp_path / "absent6.json"), "--fresh7-set", str(tmp_path / "absent7.json"),
            "--fresh8-set", str(tmp_path / "absent8.json")]
    benchmark.main([*sets, "--repeats", "1"])
    out = capsys.readouterr().out
    assert "Pass the statue" not in out and "1 fresh2-set failures not shown" in out
    assert "Robot three" not in out and "1 fresh3-set failures not shown" in out
    result = json.loads(out.splitlines()[-1])
    assert (result["exact_fresh"], result["exact_fresh2"], result["n_fresh2"]) == (1.0, 0.5, 2)
    assert (result["exact_fresh3"], result["n_fresh3"]) == (0.0, 1)
    assert len(result["targets_checked_on"]) == 3 and result["meets_targets"] is False
    benchmark.main([*sets, "--repeats", "1", "--show-heldout-failures"])
    shown = capsys.readouterr().out
    assert "second fresh held-out set (frozen before round 3) #2: Pass the statue" in shown
    assert "third fresh held-out set (frozen before round 4) #1: Robot three" in shown


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # people and the things they carry name no place; where they are does
    ("Wave to the woman at the phone box, then go to the gate.", ["phone box", "gate"], []),
    ("Pick up the parcel at the shed and take it to the gate.", ["shed", "gate"], []),
    ("Buy a drink at the kiosk, then stop at the bench.", ["kiosk", "bench"], []),
    ("We got lost, so just go to the barn.", ["barn"], []),
    # labels naming the goal or a point of the route
    ("Target water tank. Via hay bale.", ["hay bale", "water tank"], []),
    ("Proceed to waypoint gate, then checkpoint signpost.", ["gate", "signpost"], []),
    ("objective: cabin. checkpoint: water tower.", ["water tower", "cabin"], []),
    # corrections, also of several landmarks at once
    ("Go to the barn, oh wait, the silo.", ["silo"], []),
    ("Go to the silo. Oh wait, I meant the mill.", ["mill"], []),
    ("Visit the pond and the mill. Actually, make that the barn and the mill.", ["barn", "mill"], []),
    ("Drive to the gate, hmm, actually no, the shed, and then the tank.", ["shed", "tank"], []),
    # a negation of order only; a place visited again
    ("Don't go to the mill before the barn.", ["barn", "mill"], []),
    ("Go to the pond, then go there again after the mill.", ["pond", "mill", "pond"], []),
    # a fallback sentence is no part of the route, a plain condition is
    ("Go to the barn. If the barn is locked, go to the shed instead.", ["barn"], []),
    ("Stop at the silo. Otherwise, the mill.", ["silo"], []),
    ("Go to the barn. If you see the silo, stop at the mill.", ["barn", "silo", "mill"], []),
    # a story sets the scene; the request refers to it
    ("My brother is waiting at the silo. Go past the barn and meet him there.", ["barn", "silo"], []),
    ("I left my hat at the picnic table. Go there, then to the gate.", ["picnic table", "gate"], []),
    ("I dropped my keys near the pond earlier, so go there first, and then to the barn.", ["pond", "barn"], []),
    ("I parked the van by the barn this morning. Take me to the well.", ["well"], []),
    # positions and colours said after the landmark
    ("The barn is the first stop, the silo the second.", ["barn", "silo"], []),
    ("Go to the van that is white.", ["white van"], []),
    ("There are two vans; go to the red one.", ["red van"], []),
    # how people type and talk
    ("go to the barn pleeease", ["barn"], []),
    ("Do not, under any circumstances, go past the silo. Head to the barn.", ["barn"], ["silo"]),
    ("Go to the barn adn then the silo.", ["barn", "silo"], []),
    ("go to the hai bale", ["hay bale"], []),
    ("Go to the barn but stop at the well first.", ["well", "barn"], []),
    ("Go to shed. After shed go gate.", ["shed", "gate"], []),
    ("Pass the silo and terminate at the barn.", ["silo", "barn"], []),
    ("Hold position at the barn.", ["barn"], []),
    ("Be at the barn by 5 pm.", ["barn"], []),
    ("On arrival at the barn, head to the silo.", ["barn", "silo"], []),
    ("Drive in the direction of the mill and stop there.", ["mill"], []),
    ("Visit the barn, then, if there's time, the silo.", ["barn", "silo"], []),
    ("a) shed b) gate c) water tank", ["shed", "gate", "water tank"], []),
    ("Go to the bench by the parking lot.", ["bench by the parking lot"], []),
    ("Find the well, it should be behind the barn.", ["well behind the barn"], []),
    ("Go to wherever the tractor is parked.", ["tractor"], []),
    ("At the fork, take the track to the barn.", ["barn"], []),
    ("Head towards the silo and when you see the barn, turn left to the mill.", ["silo", "barn", "mill"], []),
    ("Follow the track until it bends, then stop at the barn.", ["barn"], []),
    ("Go to the barn after the silo, and to the mill after the barn.", ["silo", "barn", "mill"], []),
    ("Drive to the solar pannels, then the hay-bale and the sign-post.", ["solar panels", "hay bale", "signpost"],
     []),
    ("Head to the kiosk (yellow), then the car (red).", ["yellow kiosk", "red car"], []),
    ("See the silo and the barn, but the barn before the silo.", ["barn", "silo"], []),
    ("Get a newspaper from the news stand, then go and sit on the bench.", ["news stand", "bench"], []),
    ("Last time you went past the barn; this time go past the silo to the mill.", ["silo", "mill"], []),
    ("My neighbour is waiting at the gate. Go and fetch her, then come back to the barn.", ["gate", "barn"], []),
    ("Have a coffee at the kiosk, then stop at the shed right behind the silo.", ["kiosk", "shed behind the silo"],
     []),
    ("Go to the barn, then to the mill as well, as soon as you can.", ["barn", "mill"], []),
    ("Travel toward the barn but don't go as far as the mill.", ["barn"], ["mill"]),
    ("Go to the barn and the silo. Wait, the other way round.", ["silo", "barn"], []),
    ("First the barn. Hmm, no, the silo. Then the mill.", ["silo", "mill"], []),
    ("Go to the big barn, sorry, the small one.", ["small barn"], []),
    ("Go to the van by the barn... I mean the one by the silo.", ["van by the silo"], []),
    ("Go to the bench north of the barn.", ["bench north of the barn"], []),
    ("yo go to the barn real quick then the silo k thx", ["barn", "silo"], []),
    ("Go to the barn... no... the silo.", ["silo"], []),
    ("Head for the barn, or actually the mill.", ["mill"], []),
    ("Go to the van, the one that's painted blue.", ["blue van"], []),
    ("Head to the big fountain in the middle of the park.", ["big fountain in the middle of the park"], []),
    ("Thanks for your help earlier. Now please go to the barn.", ["barn"], []),
    ("Go to the barn and/or the silo, along with the mill, and don't forget the well.",
     ["barn", "silo", "mill", "well"], []),
    ("Go to the mill; the barn comes before it, and the silo before the barn.", ["silo", "barn", "mill"], []),
    ("Your mission: go to the barn, then the silo.", ["barn", "silo"], []),
    ("Your task: reach the mill. Go past the barn and the silo.", ["barn", "silo", "mill"], []),
    ("Need the bot at the barn asap, via the silo.", ["silo", "barn"], []),
    ("You could go to the barn via the silo, if that works.", ["silo", "barn"], []),
    ("Do the rounds: barn, silo, mill.", ["barn", "silo", "mill"], []),
    ("Go up to the top of the hill by the windmill.", ["windmill"], []),
    ("The barn, preceded by the silo.", ["silo", "barn"], []),
    ("Touch base at the mill, then head to the barn.", ["mill", "barn"], []),
    ("Don't go past the barn; stop at it.", ["barn"], []),
    ("Go past the silo, but don't go past the mill; stop there.", ["silo", "mill"], []),
    ("Go past the silo, but don't go past the mill.", ["silo"], ["mill"]),
    ("The barn is your goal; the mill is not.", ["barn"], ["mill"]),
    ("The goal isn't the mill, it's the barn.", ["barn"], ["mill"]),
    ("Go to the barn but not before the silo.", ["silo", "barn"], []),
    ("The barn is last, the silo first, the mill in between.", ["silo", "mill", "barn"], []),
    ("The barn at the end; the silo at the start; the mill in the middle.", ["silo", "mill", "barn"], []),
    ("goto barn then goto silo", ["barn", "silo"], []),
    ("stop at the bench nxt to the silo, then the kisok opposit the statue", ["bench next to the silo",
                                                                            "kiosk opposite the statue"], []),
    ("wait at the barn 4 a bit then 2 the silo", ["barn", "silo"], []),
    ("shed / gate | water tank", ["shed", "gate", "water tank"], []),
    ("go to bin then lamp post then pond", ["bin", "lamp post", "pond"], []),
    ("Drive to the litter bin, then the lamppost.", ["litter bin", "lamppost"], []),
    ("Go to the shed, the gate and the hut, with the hut first.", ["hut", "shed", "gate"], []),
    ("Visit the barn, the silo and the mill, with the barn last.", ["silo", "mill", "barn"], []),
    ("The white van is parked next to the barn. Go there.", ["white van parked next to the barn"], []),
    ("The mill needs to be the final stop. Go by the barn.", ["barn", "mill"], []),
    ("There is no need to visit the mill; go to the barn.", ["barn"], ["mill"]),
    ("Why don't you go to the barn and then the mill?", ["barn", "mill"], []),
    ("A quick trip: the barn and back to the mill.", ["barn", "mill"], []),
    ("Go to within a metre of the barn.", ["barn"], []),
    ("The farmer said the mill is stuck, so avoid it and go to the barn.", ["barn"], ["mill"]),
    ("I think the barn is over by the big rock. Can you find it?", ["barn by the big rock"], []),
    ("There's a red bollard at the start of the track; go past it and stop at the barn.",
     ["red bollard at the start of the track", "barn"], []),
    ("The barn is near the gate. Go to the barn. Then the silo.", ["barn near the gate", "silo"], []),
    ("Go to the barn, the mill is locked.", ["barn"], ["mill"]),
    ("The mill is locked, go to the barn instead.", ["barn"], ["mill"]),
    ("The blue car belongs to my wife. Drive to it.", ["blue car"], []),
    ("I remember a big tree near the barn. Go to the tree.", ["big tree near the barn"], []),
    ("I'm not sure where the kiosk is, but it's near the barn I think. Take me there.", ["kiosk near the barn"], []),
    ("The last stop is the barn; the first, the silo.", ["silo", "barn"], []),
    ("Go to the barn, then the silo, then back to it.", ["barn", "silo", "barn"], []),
    ("Shed (1), gate (2), water tank (3).", ["shed", "gate", "water tank"], []),
    ("Go to the big barn, then the small one, then the silo between them.", ["big barn", "small barn", "silo"], []),
    ("The gate's the goal; the barn and the silo on the way, in that order.", ["barn", "silo", "gate"], []),
    ("The barn's the first place to go, and the silo's the second.", ["barn", "silo"], []),
    ("After you've finished at the barn, go to the silo.", ["barn", "silo"], []),
    ("Once you have photographed the barn and toured the silo, stop at the mill.", ["barn", "silo", "mill"], []),
    ("Go to the barn which is near to the silo.", ["barn near to the silo"], []),
    ("Go to the kiosk who is yellow.", ["yellow kiosk"], []),
    ("Pay the barn a visit, then hang a left at the silo and park it by the mill.", ["barn", "silo", "mill"], []),
    # warnings are avoidance
    ("Go everywhere except the pond: the barn, then the silo.", ["barn", "silo"], ["pond"]),
    ("The mill is wet; keep off it and head to the barn.", ["barn"], ["mill"]),
    ("Keep off the flower beds and go to the barn.", ["barn"], ["flower beds"]),
    ("There's a wedding at the mill, so don't go near it. Take me to the barn.", ["barn"], ["mill"]),
    ("Go to the barn. The silo is under repair, so don't go near it.", ["barn"], ["silo"]),
    ("Stay at least 10 metres from the pond on your way to the barn.", ["barn"], ["pond"]),
    ("Watch out for the pond on the way to the barn.", ["barn"], ["pond"]),
    ("Give the silo a wide berth and go to the mill.", ["mill"], ["silo"]),
    ("Scratch the mill; go to the barn.", ["barn"], ["mill"]),
    # found by the third round's tuning batches:
    # an aside between commas keeps a negation going; one after a noun leaves the nouns apart
    ("Go to the barn; do not, however, pass the silo.", ["barn"], ["silo"]),
    ("Visit the mill and the barn, please, the barn first.", ["barn", "mill"], []),
    # a purpose ends a negation's scope; 'anywhere but', 'other than', 'keep him away from', 'careful near' avoid
    ("Take the lane, avoiding the pond, to get to the mill.", ["mill"], ["pond"]),
    ("Anywhere but the pond - take me to the barn.", ["barn"], ["pond"]),
    ("Walk the dog to the barn and keep him away from the pond.", ["barn"], ["pond"]),
    ("Careful near the silo, and go to the mill.", ["mill"], ["silo"]),
    ("The silo must not be passed. Head to the mill.", ["mill"], ["silo"]),
    ("The pond is slippery; don't go there. Go to the barn.", ["barn"], ["pond"]),
    ("Hazards - pond. Go to the barn, then the mill.", ["barn", "mill"], ["pond"]),
    # order: reversing the steps before, a stop on the way, the ordinal that counts from a landmark
    ("The barn then the mill - no, swap those.", ["mill", "barn"], []),
    ("Go from the silo to the mill, stopping at the barn.", ["silo", "barn", "mill"], []),
    ("Go to the second oak after the barn.", ["second oak after the barn"], []),
    ("Go to the mill after the silo, and to the silo after the barn.", ["barn", "silo", "mill"], []),
    ("The barn, then the mill. That order, not the other way round.", ["barn", "mill"], []),
    # what names no place: things, generic words however described, an infinitive's or an added verb's object
    ("I'd love a photo of the mill, then a coffee at the barn.", ["mill", "barn"], []),
    ("It's a lovely day, so let's go to the barn.", ["barn"], []),
    ("Go to the barn to feed the chickens.", ["barn"], []),
    ("Go to the mill and oil the wheel, then the barn.", ["mill", "barn"], []),
    ("Go to the mill, then return to base at the barn.", ["mill", "barn"], []),
    ("Take the robot to the barn while I wait at the mill.", ["barn"], []),
    # one landmark said again more exactly, or presented by 'there is', or described by 'it's there, next to'
    ("Go to the mill, the old mill by the pond, and wait.", ["old mill by the pond"], []),
    ("There's a barn behind the silo. Go to that barn.", ["barn behind the silo"], []),
    ("Go to the barn. It's there, next to the silo.", ["barn next to the silo"], []),
    ("Head for the mill, the one at the far end of the field.", ["mill at the far end of the field"], []),
    # 'them' after a 'there are' list is all of it; a fallback or exception after a comma is no part of the route
    ("There are two things to see: the barn and the mill. Visit them in reverse order.", ["mill", "barn"], []),
    ("Go to the barn if it's open, otherwise the mill.", ["barn"], []),
    ("Go to the mill unless there's a crowd.", ["mill"], []),
    ("Dodge the puddles and go to the barn.", ["barn"], ["puddles"]),
    ("Head to the mill; you'll see the barn on your left as you go.", ["barn", "mill"], []),
    ("Steer clear of the silo as you head to the barn.", ["barn"], ["silo"]),
    ("Go to the mill that's not broken.", ["mill"], []),
    ("Avoid the crowd by the silo and head to the barn.", ["barn"], ["silo"]),
    ("Go down the lane past the silo, avoiding the pond, to the barn.", ["silo", "barn"], ["pond"]),
    ("There should be a mill after the barn; go to it, then to the silo.", ["mill after the barn", "silo"], []),
    ("Head to the barn. Go past the silo; it's on the way.", ["silo", "barn"], []),
    ("For the love of god, go to the barn already.", ["barn"], []),
    ("Drive to the barn at a slow pace, then at 5 km/h to the mill.", ["barn", "mill"], []),
    ("Go to the barn after the rain stops.", ["barn"], []),
    ("Somebody left a crate by the mill; go to the barn.", ["barn"], []),
    ("Last week we went to the mill. This week, go to the barn.", ["barn"], []),
    ("Destination gate, waypoint signpost, avoid bollard.", ["signpost", "gate"], ["bollard"]),
    ("End: barn | Start: silo | Via: mill", ["silo", "mill", "barn"], []),
    ("The robot is requested to avoid the silo and to go to the barn.", ["barn"], ["silo"]),
    ("Make sure the robot does not pass the pond on its way to the barn.", ["barn"], ["pond"]),
    ("i) the barn ii) the mill", ["barn", "mill"], []),
    ("go past da mill to da barn", ["mill", "barn"], []),
    ("As a tourist, I'd love to see the mill and then the barn.", ["mill", "barn"], []),
    ("The kiosk man said the toilets are behind the barn. Take me to the toilets.", ["toilets behind the barn"], []),
    ("Meet my friend at the mill; she's wearing red. Then go to the barn.", ["mill", "barn"], []),
    ("Our picnic is at the table by the mill. Get there via the barn.", ["barn", "table by the mill"], []),
    # a goal named as an aim; a relation of several words keeps a surface whole
    ("Reaching the mill is the aim; pass the barn en route.", ["barn", "mill"], []),
])
def test_second_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the tuning set (instructions_tuning.json; the second round's batches and the third's),
    tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


def test_a_surface_said_to_be_wet_is_no_way_to_keep_to(parser):
    result = parser.parse("The lawn is wet, so take the path to the barn.")
    assert (result.phrases, result.stay_on) == (["barn"], ("path",))


def test_a_surface_named_by_a_relation_of_several_words_is_one_surface(parser):
    result = parser.parse("Take the path to the left of the pond to get to the barn.")
    assert (result.phrases, result.stay_on) == (["barn"], ("path to the left of the pond",))


def test_a_surface_not_to_leave_is_one_to_keep_to(parser):
    assert parser.parse("Don't leave the dirt track; drive to the barn.").stay_on == ("dirt track",)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # ordering verbs and 'ahead of'
    ("The barn follows the mill.", ["mill", "barn"], []),
    ("The mill precedes the barn.", ["mill", "barn"], []),
    ("Do the barn ahead of the mill.", ["barn", "mill"], []),
    ("Go to the barn but go to the mill ahead of that.", ["mill", "barn"], []),
    # ', just X' after a negation is gone to; 'give X a wide berth' avoids only X
    ("No need to visit the pond, just the barn.", ["barn"], ["pond"]),
    ("Go to the barn but give the pond a wide berth.", ["barn"], ["pond"]),
    # carried things, politeness idioms and chat shorthand name no place
    ("Head to the barn. My bags are in it.", ["barn"], []),
    ("Any chance you could swing past the mill before heading to the barn?", ["mill", "barn"], []),
    ("go to barn, dnt go near pond", ["barn"], ["pond"]),
])
def test_fourth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the fourth round's tuning batches (instructions_tuning.json, ids 2508-2693), tried on
    sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


def test_a_landmark_on_a_way_names_the_way_there(parser):
    result = parser.parse("Go to the mill on the footpath, then to the barn on the pavement.")
    assert (result.phrases, result.stay_on) == (["mill", "barn"], ("footpath", "pavement"))
    assert parser.parse("Go to the bench on the lawn.").phrases == ["bench on the lawn"]  # a lawn is no way along


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a negation without punctuation ends where a new request begins
    ("dont stop at the pond just go to the barn", ["barn"], ["pond"]),
    ("no not the fountain go to the barn", ["barn"], ["fountain"]),
    # a purpose ends at its verb; a position or 'just before it' said of a clause's subject places it alone
    ("To reach the barn you must first pass the mill and then the well.", ["mill", "well", "barn"], []),
    ("The barn should be visited last, the mill first.", ["mill", "barn"], []),
    ("The barn is the final stop, and the well is just before it.", ["well", "barn"], []),
    # a fallback after ', but if' when the sentence says 'instead'
    ("Go to the barn, but if the queue is long, go to the mill instead.", ["barn"], []),
    # position labels in any order
    ("The barn is stop number two; the mill is stop number one.", ["mill", "barn"], []),
    ("The barn is stop 2, the mill stop 1.", ["mill", "barn"], []),
    ("The last place is the barn and the first is the mill, with the well in between.", ["mill", "well", "barn"], []),
    ("Your first port of call is the mill, your next the barn.", ["mill", "barn"], []),
    # 'following' as 'after'; ', having first X' after a then-chain; a trailing 'backwards'
    ("The barn should be visited following the mill.", ["mill", "barn"], []),
    ("Drive to the barn, then the mill, having first visited the well.", ["well", "barn", "mill"], []),
    ("The barn, the mill, the well, backwards.", ["well", "mill", "barn"], []),
    # 'getting dark' describes no landmark; how busy a place is, before its name, is part of it
    ("Drive to the barn. It's getting dark. Hurry.", ["barn"], []),
    ("Visit the mill, but avoid the busy kiosk.", ["mill"], ["busy kiosk"]),
    ("Visit the two barns one after another, nd then the mill.", ["two barns", "mill"], []),
    ("The mill, at your earliest convenience, I am in a hurry innit", ["mill"], []),
    # 'starting with X' in a list; 'the second one' said of a landmark is its position
    ("See the barn, the mill and the well, starting with the well.", ["well", "barn", "mill"], []),
    ("The barn is the last one, the well is the second one and the mill the first one.", ["mill", "well", "barn"], []),
    # 'from X to Y and back again' returns to X; 'but visit X first' right after X's own step
    ("Take me from the barn to the mill and back again.", ["barn", "mill", "barn"], []),
    ("Visit the barn. Visit the mill. But visit the mill first.", ["mill", "barn"], []),
    # 'head towards X, but stop at Y': X is only a heading
    ("Head towards the barn, but stop at the mill halfway.", ["mill"], []),
])
def test_fifth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the fifth round's tuning batches (instructions_tuning.json, ids 2694-), tried on
    sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


def test_a_position_label_orders_only_when_every_landmark_has_one(parser):
    assert parser.parse("The barn is stop two, then go to the mill.").phrases == ["barn", "mill"]
    assert parser.parse("Go to the first bench, then the mill.").phrases == ["first bench", "mill"]


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a label before its landmark is a position, after a comma or semicolon too; 'X comes in between'
    ("Stop number two is the mill; stop number one is the barn.", ["barn", "mill"], []),
    ("Stop two is the well, stop one is the mill, and stop three the barn.", ["mill", "well", "barn"], []),
    ("The last stop is the mill, the first is the well, and the barn comes in between.", ["well", "barn", "mill"], []),
    # 'wait, the small one' corrects the landmark just named
    ("Head to the big barn. Wait, the small one.", ["small barn"], []),
    ("Go to the red gate, wait, the green one.", ["green gate"], []),
    # a goal denied: 'X isn't the goal', 'X is not where you stop' avoid X
    ("The mill isn't the goal. The barn is.", ["barn"], ["mill"]),
    ("The well is not your final destination; the barn is.", ["barn"], ["well"]),
    ("The pond is not where you stop. Go on to the mill.", ["mill"], ["pond"]),
    # a later sentence naming only where to start starts the route (a landmark already read moves there)
    ("Go to the mill, then the well. Start from the barn.", ["barn", "mill", "well"], []),
    ("Visit the barn, then the mill. Begin at the barn.", ["barn", "mill"], []),
    # possessive determiners are articles
    ("Go to his barn, then their mill.", ["barn", "mill"], []),
    # an object's part names the object
    ("Go to the door of the barn, then the well.", ["barn", "well"], []),
    ("Drive up to the roof of the mill.", ["mill"], []),
    # what a verb gives a person is no place; "X's V-ing" is 'X is V-ing'
    ("My sister is at the barn. Bring her the ladder.", ["barn"], []),
    ("My uncle's mending the fence by the mill. Take him the hammer.", ["fence by the mill"], []),
    # a thing in the singular as in the plural ('birds')
    ("Go look at the bird on the mill, then the barn.", ["mill", "barn"], []),
])
def test_sixth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the sixth round's batch (instructions_tuning.json, ids 2805-, written blind to the
    parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


def test_a_way_over_something_is_one_surface(parser):
    result = parser.parse("Take the track over the ridge to the mill.")
    assert (result.phrases, list(result.stay_on)) == (["mill"], ["track over the ridge"])


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a nickname glossed by an object's name is that object ('that's', 'which is', 'we call')
    ("Head for the Beacon, which is the green signpost, then the gate.", ["green signpost", "gate"], []),
    ("Past Big Bertha, that's the grey statue, and on to the kiosk.", ["grey statue", "kiosk"], []),
    ("Go to the bench we call the Throne and then the fountain.", ["bench", "fountain"], []),
    # a reason or a purpose after a stop names no place
    ("Go to the kiosk to photograph the menu board, then the gate.", ["kiosk", "gate"], []),
    ("Stop at the cabin because the farmer wants a word, then the water tank.", ["cabin", "water tank"], []),
    ("Visit the solar panel so the engineer can read the meter, and then the gate.", ["solar panel", "gate"], []),
    ("Go to the statue, where the tour guides meet, then the fountain.", ["statue", "fountain"], []),
    ("Go to the kiosk for juice, then the bus stop.", ["kiosk", "bus stop"], []),
    # a vague 'thing' named after it: the named object, with its colour and size
    ("Go to the big red thing, the phone box, then the green one, the kiosk.", ["big red phone box", "green kiosk"],
     []),
    # what is carried is no place; nor is what a person has or wears
    ("Take the crate to the signpost, then the hut.", ["signpost", "hut"], []),
    ("Can you find the boy with the kite by the slide?", ["slide"], []),
    # a list said in reverse, or numbered out of order, is in travel order
    ("Backwards from the end: gate, kiosk, fountain.", ["fountain", "kiosk", "gate"], []),
    ("Stops: (2) kiosk, (3) gate, (1) statue.", ["statue", "kiosk", "gate"], []),
    # labels and roles that exclude, and the ones that only say a step
    ("Goal: gate. Keep-out: fountain.", ["gate"], ["fountain"]),
    ("Waypoints:\n  statue - pass\n  kiosk - avoid\n  gate - stop", ["statue", "gate"], ["kiosk"]),
    # avoidance said another way; a remark on who is there is no visit
    ("Go to the gate, keeping wide of the hay bale.", ["gate"], ["hay bale"]),
    ("Go to the cabin, but don't stop at the shed, someone's painting it.", ["cabin"], ["shed"]),
    # said again, better ('the slide the orange slide'); 'or no' corrects; homophones
    ("go to the kiosk the blue kiosk and then the gait", ["blue kiosk", "gate"], []),
    ("Go to the fountain, or no, the statue.", ["statue"], []),
])
def test_seventh_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the seventh round's two batches (instructions_tuning.json, ids 3025-, each written
    blind to the parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # the eighth round: people, their aids and animals, days and seasons name no place
    ("My dad uses crutches, so take him from the gate to the bench by the kiosk.", ["gate", "bench by the kiosk"],
     []),
    ("Check on the goats near the cabin, then go to the water tank.", ["cabin", "water tank"], []),
    ("We're having lunch on Sunday, so wait at the picnic table.", ["picnic table"], []),
    # a thing left somewhere and fetched keeps its place; one only carried does not
    ("I dropped my wallet by the fountain. Can you fetch it and bring it to the gate?",
     ["wallet by the fountain", "gate"], []),
    ("I lost my glasses near the shed. Grab them, please.", ["glasses near the shed"], []),
    # arrows and pictographs
    ("\U0001F6A9 gate \u27A1\uFE0F statue \u27A1\uFE0F kiosk \u2705", ["gate", "statue", "kiosk"], []),
    ("hut \u21D2 water tank \u21D2 gate \U0001F44D", ["hut", "water tank", "gate"], []),
    # 'halfway between X and Y' is one landmark's relation
    ("Park at the bin halfway between the statue and the gate.", ["bin halfway between the statue and the gate"], []),
    # numbers after a colon or an equals sign, or after the item, order it
    ("2: kiosk, 3: gate, 1: statue", ["statue", "kiosk", "gate"], []),
    ("WP2=shed WP1=hut WP3=gate", ["hut", "shed", "gate"], []),
    ("WP1=hut, WP2=shed. Stop at WP2.", ["hut", "shed"], []),
    ("Gate is (2), statue is (1).", ["statue", "gate"], []),
    # back to where one started is the start again; 'back to them' a revisit
    ("Begin at the kiosk, visit the statue, then come back to where you started.", ["kiosk", "statue", "kiosk"], []),
    ("Go to the hay bales, then the cabin, then back to them.", ["hay bales", "cabin", "hay bales"], []),
    # 'skip it', 'no need to visit them' after the thing is named; a denied goal before the goal's sentence
    ("The kiosk is shut, so skip it and head to the gate.", ["gate"], ["kiosk"]),
    ("The hay bales were moved, no need to visit them; go to the cabin.", ["cabin"], ["hay bales"]),
    ("The statue is not the goal. The goal is the fountain.", ["fountain"], ["statue"]),
    # what happened to a thing, told in the past, sets the scene
    ("The red signpost fell over last week; go to the green signpost.", ["green signpost"], []),
    ("My bike broke down by the gate. Anyway, head to the kiosk.", ["kiosk"], []),
    ("The fountain's been drained, so go to the statue.", ["statue"], []),
    # 'of the two X, the bigger one', 'the smaller of the two Xs'
    ("Of the two cabins, stop at the smaller one.", ["smaller cabin"], []),
    ("Go to the larger of the two hay bales.", ["larger hay bale"], []),
    # 'backwards please', 'a full loop', 'with it behind you', a negated question, 'cuz', more labels
    ("Gate, hut, water tank, backwards please.", ["water tank", "hut", "gate"], []),
    ("Do a full loop around the fountain, then stop at the kiosk.", ["fountain", "kiosk"], []),
    ("Start at the gate and, with it behind you, drive to the shed.", ["gate", "shed"], []),
    ("Couldn't you just go to the gate without passing the statue?", ["gate"], ["statue"]),
    ("go to the kiosk cuz im hungry then the bench", ["kiosk", "bench"], []),
    ("dest: gate; origin: statue", ["statue", "gate"], []),
    ("pts: hut, shed. excl: tank.", ["hut", "shed"], ["tank"]),
    # a surface kept off goes nowhere
    ("Avoid the cobbles and go to the fountain.", ["fountain"], []),
    # the ninth round: who does what: crews, guests and grooms name no place; the robot named as a subject is no landmark
    ("The film crew sets up at the fountain; go there, then the gate.", ["fountain", "gate"], []),
    ("The guests gather at the hut, so start there and end at the water tank.", ["hut", "water tank"], []),
    ("The vehicle shall proceed to the kiosk and halt at the statue.", ["kiosk", "statue"], []),
    # formal avoidance after its object
    ("The slide shall be avoided. Go to the bench.", ["bench"], ["slide"]),
    ("The gate shall not be approached; head for the cabin.", ["cabin"], ["gate"]),
    # a request reported is still the request
    ("The ranger said to avoid the fountain and go to the statue.", ["statue"], ["fountain"]),
    ("My boss told me to go to the shed first and then the hut.", ["shed", "hut"], []),
    # chat edits correct what came before
    ("go to the bench\n*kiosk", ["kiosk"], []),
    ("go to the hut. EDIT: the cabin", ["cabin"], []),
    ("the gate pls, actually nvm, the statue", ["statue"], []),
    # a few words of French and Spanish, chat shorthand
    ("vamos al kiosk, luego the gate", ["kiosk", "gate"], []),
    ("allez to the fountain, puis the statue", ["fountain", "statue"], []),
    ("need u at the kiosk rn xD", ["kiosk"], []),
    # relations to no object, or to people coming along, are no qualifier
    ("Stop at the gate on a bearing of 090, then the shed.", ["gate", "shed"], []),
    ("go to the bench w/ the kids", ["bench"], []),
    # an adverb before a participle stays in the name; 'lastly, after ...' orders by the 'after'
    ("Go to the freshly painted signpost.", ["freshly painted signpost"], []),
    ("Lastly, after the kiosk and the statue, go to the gate.", ["kiosk", "statue", "gate"], []),
    # stations and points are labels, not places; 'watching out for' avoids
    ("Station 1 is the gate, station 2 the hut.", ["gate", "hut"], []),
    ("Drive to the cabin, watching out for the hay bales.", ["cabin"], ["hay bales"]),
    # the tenth round: a sentence about other things names no place; one asking to go does, and a title
    ('The printer is out of paper again. Head to the kiosk, then the statue.', ['kiosk', 'statue'], []),
    ('Go to the fountain. Then the windmill.', ['fountain', 'windmill'], []),
    ('Litter patrol: the kiosk, then the statue.', ['kiosk', 'statue'], []),
    # on the way back to a place: a stop before returning there; 'whichever X is closer to Y'; formal passives
    ('Leave from the kiosk, head to the statue, and on the way back to the kiosk stop at the bench.',
     ['kiosk', 'statue', 'bench', 'kiosk'], []),
    ('Stop at whichever bench is closer to the gate.', ['bench closer to the gate'], []),
    ('The kiosk is to be reached first, after which the robot is to be parked at the statue.', ['kiosk', 'statue'], []),
    # tables, JSON-ish objects and 'key=value' labels
    ('| order | place |\n|---|---|\n| 2 | kiosk |\n| 1 | gate |', ['gate', 'kiosk'], []),
    ('| thing | what |\n|---|---|\n| statue | goal |\n| fountain | avoid |', ['statue'], ['fountain']),
    ('{"start": "gate", "end": "kiosk", "surface": "gravel path"}', ['gate', 'kiosk'], []),
    ('route: start=kiosk; end=gate', ['kiosk', 'gate'], []),
    # surfaces, foreign connectives, people, 'drop' as a position noun, 'tell them', 'the latter' of a list
    ('Keep to the grass strip and go to the kiosk.', ['kiosk'], []),
    ('Go to the statue, und dann the fountain, danke.', ['statue', 'fountain'], []),
    ('Skip the kiosk, the judges sit there, and go to the gate.', ['gate'], ['kiosk']),
    ('The second drop is the kiosk and the first is the gate.', ['gate', 'kiosk'], []),
    ('The hikers are resting behind the shed. Go to the gate and tell them to come.', ['gate'], []),
    ('The gate and the slide are on the list. Visit the latter first, then the former.', ['slide', 'gate'], []),
])
def test_eighth_to_tenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the eighth to tenth rounds' six batches (instructions_tuning.json, ids 3419-4601,
    each written blind to the parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a phrase naming no park object, beside ones that do, is a place only where the way's words put it
    ("Head to the kiosk, count the ducks, then go to the statue.", ["kiosk", "statue"], []),
    ("Drive to the hut and tell them the delivery is late.", ["hut"], []),
    ("Go to the boathouse, then the lamppost.", ["boathouse", "lamppost"], []),
    ("The slide, the swing, and the slide once more.", ["slide", "swing", "slide"], []),
    # a negation ends where the way goes on ('while you', 'as you', a clause with its own subject)
    ("Avoid the pond while you drive to the boathouse.", ["boathouse"], ["pond"]),
    ("Keep away from the fountain as you head to the barn.", ["barn"], ["fountain"]),
    ("Stay off the lawn while driving to the gate.", ["gate"], []),
    ("Don't stop at the kiosk, your goal is the gate.", ["gate"], ["kiosk"]),
    # 'X + Y' lists and 'label = value' steps
    ("Goal = statue; via = kiosk + bench.", ["kiosk", "bench", "statue"], []),
    ("Sequence = gate > kiosk > statue", ["gate", "kiosk", "statue"], []),
    # steps numbered out of order; back where it started; detours around what to avoid
    ("Step 2: the gate. Step 3: the statue. Step 1: the kiosk.", ["kiosk", "gate", "statue"], []),
    ("Leave from the shed, loop out to the tank, and finish back where you started.", ["shed", "tank", "shed"], []),
    ("Detour around the fountain and make your way to the kiosk.", ["kiosk"], ["fountain"]),
    # fallbacks after 'and', in parentheses, after 'in case', and ending at 'instead' with the route going on
    ("Go to the shed, and if it is shut, go to the hut instead; then on to the gate.", ["shed", "gate"], []),
    ("Pass the fountain (if it's busy, use the statue instead) and stop at the kiosk.", ["fountain", "kiosk"], []),
    ("Visit the slide. In case it is busy, go to the swings instead.", ["slide"], []),
    # a person named where they are: the place
    ("Meet Anna at the kiosk, then walk her over to the gate.", ["kiosk", "gate"], []),
    ("Take the parcel to Dr. Okafor by the fountain.", ["fountain"], []),
    ("Stop at the kiosk. Then the gate.", ["kiosk", "gate"], []),
    # non-native 'after to Y' / 'after you must arrive to Y': then Y
    ("You go to the shed, after to the tank, after to the gate, finish.", ["shed", "tank", "gate"], []),
    ("Go to the kiosk, after you pass the fountain.", ["fountain", "kiosk"], []),
    # 'is your second' as 'is your second stop'; 'the smaller of the two' of a group named before
    ("The shed is your second, and the gate is your first.", ["gate", "shed"], []),
    ("There are two benches by the slide; stop at the bigger of the two.", ["bigger bench"], []),
    # a landmark named again only as what 'before' / 'after' hangs on is the earlier one, in the anchor's place
    ("End at the gate; before that the red kiosk, and before the kiosk the statue.", ["statue", "red kiosk", "gate"],
     []),
    ("Go to the yellow slide, then the kiosk, then the slide again.", ["yellow slide", "kiosk", "slide"], []),
    # 'X, yeah the orange X' says X more exactly; 'stop at the last one' of a list of single places is its last
    ("Then the slide, yeah the orange slide.", ["orange slide"], []),
    ("Route: red gate, green gate, black gate, and stop at the last one.", ["red gate", "green gate", "black gate"],
     []),
    ("Go past all the hay bales and stop at the last one.", ["hay bales", "last hay bale"], []),
    # a new plan replaces the old one; '..., and when you see X, stop': X is where it stops, last
    ("Go to the kiosk, then the gate. Change of plan: the statue, then the fountain.", ["statue", "fountain"], []),
    ("Go past the kiosk, and when you see the gate, stop.", ["kiosk", "gate"], []),
    # 'by the time the sun sets', 'until the gardeners finish': a time, no place ('until you arrive at X' goes on)
    ("Reach the shed by the time the sun sets.", ["shed"], []),
    ("Wait at the gate until the gardeners finish mowing, then go to the kiosk.", ["gate", "kiosk"], []),
    ("Continue past the statue until you arrive at the kiosk.", ["statue", "kiosk"], []),
    # round 12: words cut off and said again; a name repeated while the speaker finds the next words
    ("Head to the ki- kiosk and then the foun- the fountain.", ["kiosk", "fountain"], []),
    ("Drive to the shed, the shed, yes the blue one.", ["blue shed"], []),
    ("Go to the kiosk and the slide, slide first.", ["slide", "kiosk"], []),
    # corrections said as mistakes owned up to; 'X's' before 'off', 'not', 'still' is 'X is'
    ("The barn first. Sorry, I misspoke, the silo first.", ["silo"], []),
    ("The shed's off limits today; the hut is the target.", ["hut"], ["shed"]),
    # avoidance said after the landmark
    ("Go to the kiosk. Fountain: avoid.", ["kiosk"], ["fountain"]),
    ("Head for the gate; the statue can be skipped.", ["gate"], ["statue"]),
    ("The slide isn't the goal today, go to the bench.", ["bench"], ["slide"]),
    ("Skip the kiosk, the last stop is the shed.", ["shed"], ["kiosk"]),  # a negation ends at its own subject
    # a landmark counted from another ('past', 'you see after') is one landmark
    ("Park at the second bench past the fountain.", ["second bench past the fountain"], []),
    ("Go to the first kiosk you come to after the gate.", ["first kiosk after the gate"], []),
    # a noun used as a verb on what was just named ('bin them')
    ("Collect the cups from the picnic table and bin them at the kiosk.", ["picnic table", "kiosk"], []),
    ("Go to the shed, then bin them at the gate.", ["shed", "gate"], []),
])
def test_eleventh_and_twelfth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the eleventh and twelfth rounds' batches (instructions_tuning.json, ids 4602-5398, each
    written blind to the parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # ticked boxes are done, open ones are stops; Markdown emphasis; a label's bulleted list under it
    ("Jobs:\n[x] red bench\n[ ] kiosk\n[ ] white gate", ["kiosk", "white gate"], []),
    ("**Goal:** the statue\n**Avoid:** the slide", ["statue"], ["slide"]),
    ("stops:\n  - hut\n  - water tower\nexcluded:\n  - bus shelter", ["hut", "water tower"], ["bus shelter"]),
    # CSV lines as a table; a table row's letter code labels it
    ("step,where\n3,gate\n1,fountain\n2,kiosk", ["fountain", "kiosk", "gate"], []),
    ("name,what\nslide,skip\nshed,visit\ncabin,stop", ["shed", "cabin"], ["slide"]),
    ("| leg | place |\n|---|---|\n| A | statue |\n| B | bus shelter |", ["statue", "bus shelter"], []),
    # codes for the stops, read as their stops
    ("A = green slide, B = grey monument, C = bus shelter. Go B, then C, then A.",
     ["grey monument", "bus shelter", "green slide"], []),
    ("Key: A water tank, B shed, C gate. Order C-A-B.", ["gate", "water tank", "shed"], []),
    ("CP1 kiosk, CP2 blue slide, CP3 back to CP1.", ["kiosk", "blue slide", "kiosk"], []),
    ("WP2 -> fountain, WP1 -> gate, WP3 -> statue.", ["gate", "fountain", "statue"], []),
    ("Waypoint one: hut. Waypoint two: shed. End at waypoint one.", ["hut", "shed", "hut"], []),
    # a timetable in time order
    ("At 10:15 the kiosk. At 09:50 the fountain. At 11:00 the gate.", ["fountain", "kiosk", "gate"], []),
    # a demonstrative before another name of the object just named
    ("Go to the grey sculpture and circle that monument twice, then the bus shelter.",
     ["grey sculpture", "bus shelter"], []),
    # texting without vowels
    ("drv 2 th grn kiosk thn th wtr twr", ["green kiosk", "water tower"], []),
    # a question offering a choice, and its answer
    ("Q: the big slide or the small one?\nA: the small one, then the gate.", ["small slide", "gate"], []),
    # avoidance said as a preference; 'X excluded'; 'no stopping at X'; "don't go to X before it"
    ("I'd rather you stayed away from the bus shelter. Go to the kiosk.", ["kiosk"], ["bus shelter"]),
    ("Round: kiosk, gate. Fountain excluded.", ["kiosk", "gate"], ["fountain"]),
    ("No stopping at the kiosk; drive past it to the gate.", ["kiosk", "gate"], []),
    ("The gate first. Don't visit the shed before it.", ["gate", "shed"], []),
    # 'change that:', the return leg, ranks in other words, "that's blue", a state word before a colour
    ("The hut, then the tank. No, change that: the shed.", ["shed"], []),
    ("Start at the gate, go to the barn, and on the return leg to the gate stop at the well.",
     ["gate", "barn", "well", "gate"], []),
    ("Stops: the well at the front of the list, the shed after it, the gate bringing up the rear.",
     ["well", "shed", "gate"], []),
    ("Finish at the kiosk. The slide just before that. The gate at the very start.", ["gate", "slide", "kiosk"], []),
    ("Go to the slide that's blue.", ["blue slide"], []),
    ("Keep away from the crowded red kiosk and go to the gate.", ["gate"], ["crowded red kiosk"]),
    # a person waited for by name is no place
    ("Go to the fountain and wait for Omar there.", ["fountain"], []),
])
def test_thirteenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the thirteenth round's batches (instructions_tuning.json, ids 5399-5798, each written
    blind to the parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a nickname glossed anywhere stands for its object wherever it is used
    ("The Beehive, which is what the kids call the yellow kiosk, is your goal; pass the gate first.",
     ["gate", "yellow kiosk"], []),
    ("Our name for the grey statue is the Colonel. Go to the Colonel, then the fountain.",
     ["grey statue", "fountain"], []),
    ("Meet me at the Wigwam, our word for the red hut, after the water tower.", ["water tower", "red hut"], []),
    # what someone does or did sets the scene; 'go there' takes its place; a habit asked for is the route
    ("The keeper feeds the ducks at the pond. Go there, then to the gate.", ["pond", "gate"], []),
    ("Anna sold lemonade by the kiosk. Today just go to the fountain.", ["fountain"], []),
    ("My nephew always cycles from the gate to the shed and then to the water tank. Follow his route.",
     ["gate", "shed", "water tank"], []),
    # when something happens is no place and no qualifier
    ("The baker parks his van by the gate on Fridays. Go there, then the kiosk.", ["gate", "kiosk"], []),
    # scene-setting the other way round presents the object where it is
    ("Behind the shed stands a red post. Drive to it.", ["red post behind the shed"], []),
    ("Thirty metres beyond the gate sits a grey cistern. Stop at that cistern.", ["grey cistern beyond the gate"], []),
    # 'the one with X REL it' keeps its pronoun; 'then the Y beside it' is beside the stop just named
    ("Go to the hut, the one with the water tank beside it.", ["hut with the water tank beside it"], []),
    ("Go to the kiosk, then to the van parked behind it.", ["kiosk", "van"], []),
    # stops ranked out of their order in the text
    ("Put the fountain last and the kiosk first; the statue goes in the middle.", ["kiosk", "statue", "fountain"], []),
    ("The shed comes third, the gate first and the tank second.", ["gate", "tank", "shed"], []),
    ("Make the bench your final stop and the slide your first.", ["slide", "bench"], []),
    ("Number two: the hut. Number one: the gate.", ["gate", "hut"], []),
    ("The kiosk ends the route and the gate opens it.", ["gate", "kiosk"], []),
    ("The well is one, the barn two, the silo three.", ["well", "barn", "silo"], []),
    # ... but not a list already in order, a rank said before a sequence, or 'the bigger one'
    ("The fountain comes last; first the kiosk, then the gate.", ["kiosk", "gate", "fountain"], []),
    # a return said as one is its own visit, even to the goal
    ("Go to the statue, the bench and the slide, then come back to the statue at the end.",
     ["statue", "bench", "slide", "statue"], []),
    ("The hut first, then the well, and finish back at the hut.", ["hut", "well", "hut"], []),
    # a sentence-long correction of a list replaces the list before it
    ("Go to the kiosk, the gate and the slide. Actually, make that the fountain and the bench.",
     ["fountain", "bench"], []),
    ("We said the shed and the hut, but change of plan: the well and the barn.", ["well", "barn"], []),
    ("Go to the gate, the kiosk, the fountain. Now do them backwards.", ["fountain", "kiosk", "gate"], []),
    # a negation ends where the goal is said of its own subject
    ("Don't stop at the red kiosk, the blue one is where you finish.", ["blue kiosk"], ["red kiosk"]),
    # fallbacks: 'should X be ..., Y will do', 'unless ..., in which case Y', '..., but if it's shut, Y'
    ("Go to the kiosk. Should the kiosk be shut, the booth will do.", ["kiosk"], []),
    ("Go to the kiosk unless it's closed, in which case the booth.", ["kiosk"], []),
    ("Go to the hut, but if it's locked go to the shed.", ["hut"], []),
    # the place just reached, said in other words
    ("Head for the green gate; from the gateway, follow the track to the hut.", ["green gate", "hut"], []),
    ("The shed that is brown is your goal; pass the well first.", ["well", "brown shed"], []),
    # a vague thing described by what it does, then named
    ("Go to the big grey thing that stores the rain water, the water tank.", ["big grey water tank"], []),
    ("Head to the yellow post thing, the yellow bollard.", ["yellow bollard"], []),
    # the robot named between the verb and its way; 'leave X alone'; 'nowhere near'; 'send it to'
    ("Keep the robot away from the slide and send it to the bench.", ["bench"], ["slide"]),
    ("Make sure it doesn't go near the fountain on the way to the statue.", ["statue"], ["fountain"]),
    ("Leave the kiosk alone and drive to the gate.", ["gate"], ["kiosk"]),
    ("Go to the hut but nowhere near the well.", ["hut"], ["well"]),
    # what a person waiting there wears is no place; trades and roles are people
    ("Meet me at the statue, I'll be the one with the blue umbrella.", ["statue"], []),
    ("Go to the shed and wait for the electrician.", ["shed"], []),
    # an order said as a rule; 'X. The X is the green one.'; a rank already met; compared sizes
    ("The gate and the hut, but the hut must not come before the gate.", ["gate", "hut"], []),
    ("Go to the bench. The bench is the green one.", ["green bench"], []),
    ("Go to the shed, then the gate, then the hut. Shed first, please.", ["shed", "gate", "hut"], []),
    ("Visit the bigger of the two tanks, then the smaller one.", ["bigger tank", "smaller tank"], []),
    ("Go to the blue slide, um, the orange one.", ["orange slide"], []),
])
def test_fourteenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the fourteenth round's batches (instructions_tuning.json, ids 5799-6198, each written
    blind to the parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a clause opened by an unknown verb before an article is an activity: its object is a thing, its place the
    # qualifier's ('fill the X at the Y'), also after a title's colon; a third-person verb opens no activity
    ("Fill the flasks at the cistern, then go to the hut.", ["cistern", "hut"], []),
    ("Morning round: polish the plaque on the statue and wait at the kiosk.", ["statue", "kiosk"], []),
    ("Try the big hut first. If nobody answers the door, try the small one.", ["big hut"], []),
    # ... a park object it acts on stays a landmark, and a verb of visiting opens no activity
    ("Sweep the bench by the fountain, then go to the gate.", ["bench by the fountain", "gate"], []),
    ("Visit the gazebo, then the bench.", ["gazebo", "bench"], []),
    # 'return' and 'drop' before an article take a thing; a catalogue object stays a place
    ("Return the spanner to the shed.", ["shed"], []),
    ("Drop the leaflets at the kiosk and go to the gate.", ["kiosk", "gate"], []),
    # the thing a story left somewhere is fetched by 'fetch it', whatever the story said after it
    ("I left my scarf at the bench last week - tartan, a bit frayed. Fetch it and bring it to the gate.",
     ["scarf at the bench", "gate"], []),
    ("We had lunch by the kiosk and I think I left my scarf at the statue. Could you get it?",
     ["scarf at the statue"], []),
    # ... but a story with nothing left sends the robot nowhere it names
    ("My uncle painted the shed last spring. Go to the gate.", ["gate"], []),
    # a slash between words texted without spaces lists them; ranks said as numbers after an item; '#N' items
    ("kiosk/bench/gate", ["kiosk", "bench", "gate"], []),
    ("Wait at the kiosk/booth.", ["kiosk"], []),
    ("SHED 2ND, GATE 1ST", ["gate", "shed"], []),
    ("Go to the 2nd bench.", ["2nd bench"], []),
    ("#2 shed, #1 tank", ["tank", "shed"], []),
])
def test_fifteenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the fifteenth round's batches (instructions_tuning.json, ids 6199-6793, each written
    blind to the parser), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a thing left somewhere, told in the perfect or by a named person, or in a relative clause, keeps its place
    ("We've dropped my hat at the bench. Could you get it and bring it to the gate?", ["hat at the bench", "gate"],
     []),
    ("Sam left the spade at the well. Please fetch it and take it to the barn.", ["spade at the well", "barn"], []),
    ("Could you collect the rake Anna left by the fountain and take it to the shed?",
     ["rake by the fountain", "shed"], []),
    ("Jo left the mallet at the cabin. Fetch it. Then go to the gate.", ["mallet at the cabin", "gate"], []),
    # ... and a doing that tells when is no place
    ("Tom left the bucket at the well after washing the windows. Fetch it.", ["bucket at the well"], []),
    # ... also when it is asked for first and said to be left somewhere next
    ("Can you fetch my flask? I left it on the bench.", ["flask on the bench"], []),
    # a return to the start, with a sentence after it
    ("Start at the kiosk, drive across the grass to the fountain, and come back to where you started. The tyres are "
     "new.", ["kiosk", "fountain", "kiosk"], []),
    # who or what is waited for, a person met, an errand's things at a place: no place
    ("Go to the bench and wait there for the courier's van.", ["bench"], []),
    ("Go to the gate and hold it open for the lorry, then go to the shed.", ["gate", "shed"], []),
    ("Pick up the tin from the cashier at the kiosk, then go to the gate.", ["kiosk", "gate"], []),
    ("Hang the bunting at the slide, then the streamers on the bench.", ["slide", "bench"], []),
    ("Go to the gate, then join the hut inspection at the bench.", ["gate", "bench"], []),
    ("The keys are under the doormat. Go to the gate.", ["gate"], []),
    ("Be at the statue by ten with the chairs.", ["statue"], []),
    ("Meet me at the kiosk at half past, then go to the gate.", ["kiosk", "gate"], []),
    # what someone does at a landmark, said after its noun, is no part of its name
    ("I'm sitting at the fountain knitting. Bring me a tea there.", ["fountain"], []),
    # ... but a way's preposition keeps an opening in a park object
    ("Go through the gap in the hedge to the bench.", ["gap in the hedge", "bench"], []),
    # a remark with its own subject ends 'keep off'
    ("Go to the kiosk. Keep off the lawn, the tulips are flowering.", ["kiosk"], []),
    # a colour in a relative clause before 'please'; one of a plural group named by its colour is singular
    ("Go to the kiosk that is yellow please.", ["yellow kiosk"], []),
    # (round 17: the group's members are its stops, the group itself is none, as the tuning labels have it)
    ("Check the three huts - red, green, blue.", ["red hut", "green hut", "blue hut"], []),
    # 'are both off limits'; a day said at a clause's end changes no role
    ("Go to the bench. The kiosk and the fountain are both off limits.", ["bench"], ["kiosk", "fountain"]),
    ("The kiosk is not the goal today, go to the gate.", ["gate"], ["kiosk"]),
    ("Keep-out today: the fountain. Go to the gate.", ["gate"], ["fountain"]),
])
def test_sixteenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the sixteenth round's look at the tuning set's errands (batch 69, ids 6395-6594) and
    its other failures, tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a story of something left, opened by a speaker's name, a greeting, no subject, 'I think', 'I've gone and'
    ("Kim: Max left his scarf on the bench. Kim: fetch it and come to the gate.",
     ["scarf on the bench", "gate"], []),
    ("Sorry, my son left his ball under the slide. Could you get it and bring it to the gate?",
     ["ball under the slide", "gate"], []),
    ("Forgot my gloves at the kiosk, could you grab them? Then go to the gate.", ["gloves at the kiosk", "gate"], []),
    ("I guess I left my hat on the bench. Could you fetch it? Then go to the gate.", ["hat on the bench", "gate"], []),
    # 'get them' fetches the thing left, not the people the story was about
    ("I left my gloves by the statue. Can you get them? Then go to the gate.", ["gloves by the statue", "gate"], []),
    ("Honestly, I've gone and left my scarf at the bench. Could you fetch it? Then the gate.",
     ["scarf at the bench", "gate"], []),
    ("My little brother left his cap at the fountain. Could you fetch it and bring it to the kiosk?",
     ["cap at the fountain", "kiosk"], []),
    # what a landmark is 'with' is brought there when it is an errand or a container's load
    ("Go to the kiosk with the delivery, then the gate.", ["kiosk", "gate"], []),
    ("Meet the driver at the gate with a bag of apples and go to the bench.", ["gate", "bench"], []),
    # round 17's errand words: food and tools carried, the farm's animals and trades
    ("Wait for the sheepdog at the gate, then take the bread to the bench.", ["gate", "bench"], []),
    # a plural group's members named after it are the stops, the group none
    ("Inspect the two fountains, the small one first and then the big one.", ["small fountain", "big fountain"], []),
    # 'on your way back' is no 'on the way to': what it stops at comes after
    ("Go to the statue, and on your way back, stop at the kiosk again.", ["statue", "kiosk"], []),
    # the way back to a landmark named short is a return to it, not the earlier one moved
    ("Start at the red gate, go to the fountain, and on the way back to the gate stop at the kiosk.",
     ["red gate", "fountain", "kiosk", "gate"], []),
    # fallbacks: ', and if it isn't, ...', ', and should it be busy, X will do', and an 'it' the fallback moves
    ("Is the kiosk open? Go and see, and if it isn't, try the one by the gate.", ["kiosk"], []),
    ("Head for the fountain, and should it be busy, the statue will do.", ["fountain"], []),
    ("Leave the parcel at the kiosk; if it's shut, stack it by the bench instead.", ["kiosk"], []),
    # 'stop N is X' ranks as 'stop number N'
    ("Stop 3 is the red fountain, stop 1 the blue kiosk, stop 2 the green gate.",
     ["blue kiosk", "green gate", "red fountain"], []),
    ("Number three is the fountain; number one the kiosk; number two the gate.", ["kiosk", "gate", "fountain"], []),
    # a remark between dashes, with a contracted 'is', names no place
    ("Avoid the statue \u2014 the plinth's loose \u2014 and go to the kiosk.", ["kiosk"], ["statue"]),
    # a box or crate carried (no catalogue word before it, no way's word to it) is a thing, not the phone box
    ("Carry the cool box to the bench.", ["bench"], []),
    ("Leave the box at the fountain, then go to the gate.", ["fountain", "gate"], []),
    ("Take the box to the kiosk, then go to the phone box.", ["kiosk", "phone box"], []),
    # praise says nothing of how a landmark looks
    ("Show me the famous statue and then the lovely kiosk.", ["statue", "kiosk"], []),
])
def test_seventeenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the seventeenth round's look at the tuning set's errands (batch 71, ids 6794-6993,
    batch 72, ids 6994-7187) and its other failures, tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # what is passed after a step that only says where to start comes after the start
    ("Begin at the hut. Via the kiosk. Finish at the gate.", ["hut", "kiosk", "gate"], []),
    ("origin: shed; via: bench; goal: slide", ["shed", "bench", "slide"], []),
    ("Go to the gate. But go via the cabin.", ["cabin", "gate"], []),  # guard: a later 'via' is on the way
    # a landmark said again more exactly: a size said two ways, a name said whole, a sentence of the name alone
    ("go to the, um, the tank, the small one, yeah the little tank, and then the shed", ["little tank", "shed"], []),
    ("head for the hay, the hay bale, yeah, then the gate", ["hay bale", "gate"], []),
    ("Head to the bench. The bench near the kiosk. Then the gate.", ["bench near the kiosk", "gate"], []),
    ("um the hut... green hut. then the tank.", ["green hut", "tank"], []),
    ("Tank. Gate. Tank.", ["tank", "gate", "tank"], []),  # guard: a name said twice is two stops
    # 'sorry' between two names corrects the first; a greeting's 'sorry' corrects nothing
    ("take me to the statue sorry the fountain and then the kiosk", ["fountain", "kiosk"], []),
    ("Sorry, could you take me to the kiosk?", ["kiosk"], []),
    # 'change that to' replaces the list of the sentence before
    ("kiosk then bench. hmm no, change that to gate then tank", ["gate", "tank"], []),
    # a place put off to another day is no stop and not avoided; one put off 'until after' is a later stop
    ("Go to the kiosk and then the bench, the tank can wait till Monday.", ["kiosk", "bench"], []),
    ("The kiosk first; the tank can wait until after.", ["kiosk", "tank"], []),
    # what is told before a sentence opening with 'anyway' is a story, unless the request refers to it
    ("We used to fly kites by the big tank, good times. Anyway, could you go to the bench?", ["bench"], []),
    ("The kiosk on the corner is where my dad met my mum, sweet story. Anyway, head to the slide.", ["slide"], []),
    ("Who's at the kiosk now? Anyway, go there.", ["kiosk"], []),
    # what a job checks on an object names no place
    ("Drive to the red car and test its lights.", ["red car"], []),
    ("Go to the picnic table and wipe the seats.", ["picnic table"], []),
    # a sentence of 'backwards' reverses the list before it; 'the route' before a list is the list
    ("The normal order is hut, tank, gate. Backwards today, thanks.", ["gate", "tank", "hut"], []),
    ("Drive the route kiosk, bench, gate in reverse order.", ["gate", "bench", "kiosk"], []),
    # a remark after the avoided place, past a comma, names nothing to avoid; a list of avoided things stays
    ("Keep away from the tank, the ground's soggy there. Then go to the bench.", ["bench"], ["tank"]),
    ("Go to the hut, avoiding the statue, the rocks and the bushes.", ["hut"], ["statue", "rocks", "bushes"]),
])
def test_eighteenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the eighteenth round's look at the tuning set's failures (batch 73, ids 7188-7383,
    spoken restatements, stories before 'anyway', labelled routes, corrections), tried on sentences in no
    instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # the faults a check looks for and the kit of a job name no place
    ("Go to the red hut and look for any holes, then the tank.", ["red hut", "tank"], []),
    ("Stop at the water tank and see if the lid is shut, then go to the bench.", ["water tank", "bench"], []),
    # 'someone else' names no one's place; a person named after 'from' is met, nowhere
    ("Go to the van. The white one - the grey one belongs to someone else, keep away from it.", ["white van"],
     ["grey van"]),
    ("Go to the gate and collect the spare rope from Priya, then bring it to the shed.", ["gate", "shed"], []),
    # an intensifier of a state is no place to avoid
    ("go to the bench then the hut. not near the slide its mad crowded", ["bench", "hut"], ["slide"]),
    # stress without a comma
    ("Go to the shed. Do not go near the statue under any circumstances.", ["shed"], ["statue"]),
    ("Under no circumstances go near the tank. Go to the hut.", ["hut"], ["tank"]),  # guard
    # a speaker introducing themself by where they work; where they are is still a place
    ("Hi, it's Tom from the bus company. Please go to the shed and then the bench.", ["shed", "bench"], []),
    ("Hi, I'm at the kiosk. Come to me, then go to the bench.", ["kiosk", "bench"], []),  # guard
    # a surface's state told as a remark is no landmark
    ("Go to the bench and wait at the kiosk. Stay on the tarmac path, the gravel's wet.", ["bench", "kiosk"], []),
    ("Go to the hut. Keep off the lawn, the ground's soft there.", ["hut"], []),
    # numbers after the items rank them; a numbered list after a time is still the list
    ("bench (3), kiosk (1), shed (2)", ["kiosk", "shed", "bench"], []),
    ("Collect the cones before 2. My list: (3) the slide, (1) the hut, (2) the gate.", ["hut", "gate", "slide"], []),
    # 'in the reverse of that order' reverses the list before it, and a goal said after it stays last
    ("Sensors are at the red hut, the bench and the slide. Visit them in the reverse of that order and finish at "
     "the gate.", ["slide", "bench", "red hut", "gate"], []),
    ("Visit the hut, the tank and the bench, in reverse order.", ["bench", "tank", "hut"], []),  # guard
    # punctuation said aloud by dictation
    ("go to the bench full stop then the kiosk full stop thanks", ["bench", "kiosk"], []),
    # 'as you go' after an unknown verb says how, not where; after a landmark it is on the way
    ("Drive past the red car and then the bench and film it all as you go.", ["red car", "bench"], []),
    ("Go to the kiosk, then pass the hut as you go.", ["hut", "kiosk"], []),  # guard
    # something of the whole park names no place
    ("We're painting a picture of the park. Go to the kiosk.", ["kiosk"], []),
    ("Go to the gate by the fence.", ["gate by the fence"], []),  # guard: the fence stays a place
])
def test_nineteenth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the nineteenth round's look at the tuning set's failures (batch 74, ids 7384-7582, a
    new writer's realistic mix: self-introductions, dictation, remarks, numbered and reversed lists), tried on
    sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a forwarded message's sender is a person
    ("Forwarded from Tomas: 'go to the bench and then the shed.'", ["bench", "shed"], []),
    # a ticket's summary of the fault, restated by the request
    ("Job 48 - kiosk window smashed. Go to the kiosk, then the gate.", ["kiosk", "gate"], []),
    # a part read or checked on a landmark, and a landmark reported as done
    ("Morning checks: storage tank level, then the signpost, then bench hinges.", ["storage tank", "signpost", "bench"],
     []),
    ("Update: fountain done. Now the hut and then the bench.", ["hut", "bench"], []),
    # 'the shed thing, the green one'
    ("first the kiosk, then the shed thing, the green one", ["kiosk", "green shed"], []),
    # 'the bigger of the two'
    ("Head to the hut, the bigger of the two, then the gate.", ["bigger hut", "gate"], []),
    # a hesitation before 'no' corrects the stop
    ("Go to the statue. Um, no, go to the kiosk.", ["kiosk"], []),
    # a name before a verb is a person doing something there, not a stop ('Ines takes over at X')
    ("Head to the fountain, Ines takes over at the bronze statue at 4.", ["fountain"], []),
    # 'shelter' as a verb
    ("Drop the box at the kiosk and then shelter inside the wooden hut.", ["kiosk", "wooden hut"], []),
    # what someone is told is a message
    ("Tell the guard at the black gate that the fountain is broken, then go to the shed.", ["black gate", "shed"], []),
    # a couple and a dog are not places; a garden fork is a tool
    ("Take the flask to the bench, the couple's spaniel needs water.", ["bench"], []),
    ("Bring the hay fork from the shed to the hay bale.", ["shed", "hay bale"], []),
    # guards: a name at a message's head, a summary whose place is named only there, a restated 'thing', 'fork'
    # and 'shelter' as before, and 'Will' opening a question
    ("Staff rota: Ines takes over at noon. Robot, do your usual loop: shed, bench, gate.", ["shed", "bench", "gate"],
     []),  # guard
    ("Ticket 9: graffiti on the bench. Photograph it, then go to the gate.", ["bench", "gate"], []),  # guard
    ("that red hut thing, the shed, then the gate", ["red shed", "gate"], []),  # guard
    ("Go to the signpost at the fork.", ["signpost at the fork"], []),  # guard (round 21: the fork places it)
    ("Take the tarp to the gate, then wait in the shelter by the kiosk.", ["gate", "shelter by the kiosk"],
     []),  # guard
    ("Go to the hut. Will you then go to the bench?", ["hut", "bench"], []),  # guard
])
def test_twentieth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twentieth round's look at the tuning set's failures (batch 75, ids 7583-7782, a
    new writer's mix: forwarded messages, tickets, checklists, changes of mind), tried on sentences in no
    instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a clause after a comma telling what goes on with a thing or a person there is why, not a stop
    ("Go to the hut, the key is under the mat.", ["hut"], []),
    ("Stop at the green bench, the van is coming down the path soon.", ["green bench"], []),
    ("Wait by the kiosk, the gardener forgot his gloves on the gate.", ["kiosk"], []),
    ("Go to the hut, the bench is behind it, then go to the gate.", ["hut", "gate"], []),
    # a point of the way after 'at the' places the landmark before it
    ("Go to the bench at the crossroads.", ["bench at the crossroads"], []),
    ("Stop at the bin at the bend, then the hut.", ["bin at the bend", "hut"], []),
    # what a carried thing is for, what a check looks for, what to meet with
    ("Carry the flyers for the book sale to the gate, then the hut.", ["gate", "hut"], []),
    ("chek the sttaue for moss", ["statue"], []),
    ("Can you check the benhc for wasps", ["bench"], []),
    ("Meet us there with the bunting.", [], []),
    # guards: a placing clause after a comma, a description, a fork before the way, a hay fork, a person looked for
    ("Go to the hut, the bench is next.", ["hut", "bench"], []),  # guard
    ("Go to the statue, the tall one.", ["tall statue"], []),  # guard
    ("At the fork, go left to the hut.", ["hut"], []),  # guard
    ("Bring the hay fork to the hut.", ["hut"], []),  # guard
    ("Check the hut for the ranger", ["hut"], []),  # guard
    ("Look for the tank", ["tank"], []),  # guard
])
def test_twenty_first_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-first round's look at the tuning set's failures (batch 76, ids 7783-7981,
    an ordinary week of a park's users), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a sentence telling where a thing is, then 'fetch it': the thing is fetched from there
    ("My scarf is on the red bench. Fetch it and take it to the hut.", ["scarf on the red bench", "hut"], []),
    # a body part a story hurts, a drill a crew runs: no places
    ("im at the bench near the hut, hurt my ankle. come to me", ["bench near the hut"], []),
    ("Keep away from the tank, they use it for the fire drill.", [], ["tank"]),
    # guards: a landmark placed by another, a thing with no park object, a picnic placed, a list of errands
    ("The kiosk is by the gate. Go there.", ["kiosk by the gate"], []),  # guard
    ("The keys are under the mat. Go to the hut.", ["hut"], []),  # guard
    ("Our lunch is at the table by the slide. Bring the bag from the car.", ["car", "table by the slide"], []),  # guard
    ("Drop the magazines at the hut, and the leaflets to the gate.", ["hut", "gate"], []),  # guard
])
def test_twenty_second_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-second round's look at the tuning set's failures (batch 77, ids 7982-8181,
    a new writer's realistic mix), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a thing left or fallen somewhere, fetched 'for her', with an unsure 'perhaps': fetched with its place
    ("Mum left her scarf on the red bench, could you fetch it for her? She's at the hut.",
     ["scarf on the red bench", "hut"], []),
    ("I think my gloves fell near the statue. Please fetch them and bring them to the gate.",
     ["gloves near the statue", "gate"], []),
    ("i dropped my phone perhaps at the bench can you bring it to the hut", ["phone at the bench", "hut"], []),
    # 'im' texted; 'the green.' after 'not the red one'; a person's looks; a carried thing the catalogue lacks
    ("take me to the bench im tired", ["bench"], []),
    ("Go to the green kiosk. Not the red one, the green.", ["green kiosk"], ["red kiosk"]),
    ("Meet my sister at the gate, she's the short one with a dog.", ["gate"], []),
    ("Take the water bottles to the kiosk.", ["kiosk"], []),
    # a check of a state, a remark's 'it' after an avoided place, a fault looked at, a compass word's gate
    ("Check whether the kiosk is locked, then go to the bench.", ["kiosk", "bench"], []),
    ("Drive to the slide but don't go past the statue, the ground is soft around it.", ["slide"], ["statue"]),
    ("The bench by the kiosk is broken, go and look at it.", ["bench by the kiosk"], []),
    ("Visit the bench by the east gate.", ["bench by the east gate"], []),
    # where a placed thing is (a subject read as verbs, a comma), and why said after a stop ("needs fixing")
    ("The blanket is in the red hut. Bring it to the bench.", ["blanket in the red hut", "bench"], []),
    ("My walking stick is by the statue, bring it to the bench.", ["walking stick by the statue", "bench"], []),
    ("Go to the kiosk, the generator needs fixing.", ["kiosk"], []),
    # guards: a fault avoided, a closed kiosk, "not the blue one", a heading, a cool box, a person who fell
    ("The gate is broken, so avoid it.", [], ["gate"]),  # guard
    ("The kiosk is closed, go to the bench.", ["bench"], ["kiosk"]),  # guard
    ("Stop at the red kiosk, not the blue one.", ["red kiosk"], ["blue kiosk"]),  # guard
    ("Go north to the gate.", ["gate"], []),  # guard
    ("Take the cool box to the hut.", ["hut"], []),  # guard
    ("Go to the phone box.", ["phone box"], []),  # guard
    ("My son fell near the slide. Go to the slide.", ["slide"], []),  # guard
    ("Don't stop at the kiosk, go past it.", ["kiosk"], []),  # guard
    ("Go to the hut, the key is under the mat.", ["hut"], []),  # guard
])
def test_twenty_third_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-third round's look at the tuning set's failures (batch 78, ids 8182-8377,
    then batch 77), tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # 'end' as a part of the park ('at the north end', 'at our end'), not 'end at'
    ("Go to the bench at the north end, then the kiosk.", ["bench", "kiosk"], []),
    ("The party is at our end, so go to the kiosk and then the bench.", ["kiosk", "bench"], []),
    # what has run out, and a sentence telling what has happened to a landmark: no stops
    ("The kiosk has run out of ice. Go to the bench.", ["bench"], []),
    # a comma said aloud; 'the bigger one of the two'; a short typo alone as a list's item
    ("visit the fountain comma then the statue comma then the hut", ["fountain", "statue", "hut"], []),
    ("Go to the cabin, the bigger one of the two.", ["bigger cabin"], []),
    ("slide, hut, tnak, gate", ["slide", "hut", "tank", "gate"], []),
    # a carried thing whose word follows a catalogue noun ('bin bags')
    ("Carry the bin bags from the kiosk to the gate.", ["kiosk", "gate"], []),
    # "don't go that way" after a 'there is' placed by a landmark; 'route round it'
    ("There's a puddle across the path by the statue, so don't go that way; go to the hut.", ["hut"], ["statue"]),
    ("They're painting the bench, so please route round it: go to the kiosk.", ["kiosk"], ["bench"]),
    # a subject glossed between dashes by a catalogue name
    ("That odd metal drum - the water tank - is where you finish. Before that, pass the gate.",
     ["gate", "water tank"], []),
    # 'take them both' after a story listing two places; a thing lost, then said to be left somewhere
    ("We've got a poster to put up at the gate and another at the hut. Take them both, hut first.",
     ["hut", "gate"], []),
    ("My son's lost his ball, he thinks he left it by the bench. Please fetch it.", ["ball by the bench"], []),
    # a story after a speaker's opener; where a person is parked
    ("Right, so the wind knocked a sign over. Go and check the sign board by the gate.",
     ["sign board by the gate"], []),
    ("My friend says she's parked right behind the red car, take her the keys.", ["red car"], []),
    # guards: 'at the end', 'the far end of the path', "don't go there", a thing fetched, a car parked by a place,
    # a change said with a colon, a vague thing glossed, a list, bags carried
    ("Stop at the gate at the end.", ["gate"], []),  # guard
    ("Go to the far end of the path, then the kiosk.", ["kiosk"], []),  # guard
    ("The slide is wet, don't go there.", [], ["slide"]),  # guard
    ("I left my hat at the bench. Fetch it and bring it to the hut.", ["hat at the bench", "hut"], []),  # guard
    ("The red car is parked by the kiosk. Go there.", ["red car parked by the kiosk"], []),  # guard
    ("The drop-off has moved: go to the hut instead of the gate.", ["hut"], ["gate"]),  # guard
    ("The big blue thing, the solar panel, is where you stop.", ["big blue solar panel"], []),  # guard
    ("The kiosk, the statue, the hut.", ["kiosk", "statue", "hut"], []),  # guard
    ("Take the bags to the hut.", ["hut"], []),  # guard
])
def test_twenty_fourth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-fourth round's look at the tuning set's failures (batch 79, ids 8378-8576),
    tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # a job's title heading the request, a title reporting the job done, a stop reported done before 'now', and the
    # speaker's own work that 'after that' waits for
    ("Bench check: the green bench, then the red bench.", ["green bench", "red bench"], []),
    ("Kiosk repair job. Go to the blue kiosk and then the hut.", ["blue kiosk", "hut"], []),
    ("Slide cleaning done. Now go to the bench and the gate.", ["bench", "gate"], []),
    ("Sign fault near the hut. Go to the hut and wait there.", ["hut"], []),
    ("Did the kiosk. Now the statue, then the hut.", ["statue", "hut"], []),
    ("I'm sweeping the leaves round the bench. After that go to the gate.", ["gate"], []),
    # a thing said to be left somewhere and then fetched: 'left' with no subject, lost then placed across a sentence
    # end, a story reported by someone, a passive after a greeting, what is needed as 'it', where it fell from
    ("Left my scarf by the red bench, can you fetch it? I'm at the hut.", ["scarf by the red bench", "hut"], []),
    ("We've lost a kite! Sam thinks he left it at the bench. Please fetch it.", ["kite at the bench"], []),
    ("Mia's lost her gloves. She thinks they were by the statue. Bring them to the gate.",
     ["gloves by the statue", "gate"], []),
    ("The boy says they threw a frisbee behind the hut. Fetch it please.", ["frisbee behind the hut"], []),
    ("Hi all, a blue scarf was left at the kiosk. Could you bring it to the gate?",
     ["blue scarf at the kiosk", "gate"], []),
    ("Need charcoal. It's in the hut. Take it to the fountain.", ["charcoal in the hut", "fountain"], []),
    ("My keys fell out of my pocket somewhere by the bench. Please bring them to the gate.",
     ["keys by the bench", "gate"], []),
    ("I dropped my car keys by the fountain. Bring them to the hut.", ["car keys by the fountain", "hut"], []),
    # the things of a job read as no place: at both stops, what the speaker comes with, a thing fetched 'for', a role
    ("Go to the kiosk and the hut. Bins full at both.", ["kiosk", "hut"], []),
    ("Go to the hut and wait there till I come with the tractor.", ["hut"], []),
    ("Go to the bench, then the kiosk for the cool box.", ["bench", "kiosk"], []),
    ("Go to the gate and stay there as a marker.", ["gate"], []),
    # guards: what the speaker looks for, a thing 'for' at a stop, 'take it easy', a thing left, 'until I come', a
    # catalogue 'box', a title with no later mention of its head
    ("I'm looking for the picnic tables. After that I'd like to see the slide.", ["picnic tables", "slide"],
     []),  # guard
    ("Go to the bench and then the kiosk for a coffee.", ["bench", "kiosk"], []),  # guard
    ("Take it easy and go to the hut.", ["hut"], []),  # guard
    ("I left my hat at the bench. Fetch it and bring it to the hut.", ["hat at the bench", "hut"], []),  # guard
    ("Wait at the hut until I come.", ["hut"], []),  # guard
    ("Go to the red car, then the phone box.", ["red car", "phone box"], []),  # guard
    ("Go to the gate and then the phone box for the map.", ["gate", "phone box"], []),  # guard
    ("Cabin inspection: the red cabin, then the gate.", ["red cabin", "gate"], []),  # guard
])
def test_twenty_fifth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-fifth round's look at the tuning set's failures (batch 80, ids 8577-8776),
    tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # reports of stops done before the request, a job sheet's labelled title, a radio call's header
    ("I've done the bench and the kiosk. Next, can you go to the hut?", ["hut"], []),
    ("Cleaned the slide and the bench. Please go to the gate.", ["gate"], []),
    ("Checked the statue and the fountain earlier. Now go to the cabin.", ["cabin"], []),
    ("Task: leaf blowing. The bench first, then the kiosk.", ["bench", "kiosk"], []),
    ("Job: bench check (east side). Start at the gate, then the hut.", ["gate", "hut"], []),
    ("Warden to unit two, go to the kiosk then the gate, over.", ["kiosk", "gate"], []),
    # minding a park object, 'last seen', a fallback when it has moved, a wish reported, 'whichever's'
    ("Go to the hut, then the gate. Mind the bench!", ["hut", "gate"], ["bench"]),
    ("Last seen near the shed. Check there, then the gate.", ["shed", "gate"], []),
    ("My son lost his ball. Last seen near the hut. Can you fetch it?", ["ball near the hut"], []),
    ("Go to the bench. If it's been moved, try the kiosk.", ["bench"], []),
    ("The kids want to see the kiosk then the bench then the kiosk again.", ["kiosk", "bench", "kiosk"], []),
    ("Make for whichever's closer, the hut or the kiosk.", ["hut"], []),
    # a refinement then 'by', a person named before where she is, what people there are doing, a
    # message told without 'that', an apology, 'call in at', a paddock crossed
    ("Go to the bench, the red one, by the fountain.", ["red bench by the fountain"], []),
    ("Take the flask to Imogen, she's at the kiosk.", ["kiosk"], []),
    ("Take the ladder to the men at the hut, they're painting the windows.", ["hut"], []),
    ("Tell the woman at the kiosk her dog's chasing the ducks by the fountain.", ["kiosk"], []),
    ("Sorry to bother - go to the gate and then the hut.", ["gate", "hut"], []),
    ("Start at the hut, go to the gate, and on your way back to the hut call in at the kiosk.",
     ["hut", "gate", "kiosk", "hut"], []),
    ("Go to the hut, then cut across the paddock to the gate.", ["hut", "gate"], []),
    # guards: a single stop done, ', by X' with no refinement, a task label before stops, people minded,
    # a wish with no 'to', a name at its place, people's state, a message with 'that', 'whichever is'
    ("Finished the bench. Now go to the kiosk.", ["kiosk"], []),  # guard
    ("Go to the gate, by the fountain.", ["gate", "fountain"], []),  # guard
    ("Task: the bench, then the gate.", ["bench", "gate"], []),  # guard
    ("Mind the cyclists, then go to the hut.", ["hut"], []),  # guard
    ("The kids want the slide; go to the slide.", ["slide"], []),  # guard
    ("Take the gloves to Tom at the shed.", ["shed"], []),  # guard
    ("Take the tea to the lads at the hut, they're thirsty.", ["hut"], []),  # guard
    ("Tell the ranger at the gate that the kiosk is shut.", ["gate"], []),  # guard
    ("Go to the kiosk or the bench, whichever is closer.", ["kiosk"], []),  # guard
])
def test_twenty_sixth_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-sixth round's look at the tuning set's failures (batch 81, ids 8777-8976),
    tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)


@pytest.mark.parametrize("instruction, landmarks, avoid", [
    # errands handed to a show's roles, things that came to rest or were left (somewhere) and fetched, 'get my
    # X i left it on Y' unpunctuated, 'theyre', a round's title, where a met person sits, what a person wears
    ('Give this badge to the steward at the kiosk, then go to the gate.', ['kiosk', 'gate'], []),
    ('Take the script to the usher by the arch.', ['arch'], []),
    ("My son's ball came down near the hut. Can you fetch it and bring it to the bench?",
     ['ball near the hut', 'bench'], []),
    ('our kite landed by the shed, can you bring it back to us at the gate?', ['kite by the shed', 'gate'], []),
    ('my keys fell out at the kiosk can u grab them and bring them to the bench', ['keys at the kiosk', 'bench'], []),
    ('we lost the ball it went over by the shed. get it and bring it to the bench', ['ball by the shed', 'bench'], []),
    ('I dropped my gloves somewhere near the statue, get them and take them to the hut.',
     ['gloves near the statue', 'hut'], []),
    ('I left my walking stick by the gate. Bring it to the hut.', ['walking stick by the gate', 'hut'], []),
    ('can u get my bag i left it on the bench by the kiosk', ['bag on the bench by the kiosk'], []),
    ('go to the kiosk then the hut, skip the bench theyre wet', ['kiosk', 'hut'], ['bench']),
    ('Bin run: hut, kiosk, bench.', ['hut', 'kiosk', 'bench'], []),
    ("Meet Gran at the kiosk, she'll be sitting on the bench there, then walk her to the hut.", ['kiosk', 'hut'], []),
    ("Check the hut, then the shed - we're looking for a girl in a red coat.", ['hut', 'shed'], []),
    # guards: a thing lost somewhere (where to look), a person at a stop, a closed stop avoided, a bare title,
    # a meeting with no seat, a person's coat before where they are, a thing dropped at a stop
    ('My son lost his cap somewhere near the slide. Please look, then bring it to me at the hut.',
     ['slide', 'hut'], []),  # guard
    ('Take the flask to the lady at the kiosk.', ['kiosk'], []),  # guard
    ('Go to the kiosk. The gate is closed.', ['kiosk'], ['gate']),  # guard
    ('Round: gate, kiosk, bench.', ['gate', 'kiosk', 'bench'], []),  # guard
    ('Meet Gran at the kiosk, then walk her to the hut.', ['kiosk', 'hut'], []),  # guard
    ('Look for the man in the red coat by the kiosk.', ['kiosk'], []),  # guard
    ('I dropped my glove at the bench. Bring it to the gate.', ['glove at the bench', 'gate'], []),  # guard
])
def test_twenty_seventh_round_constructions(parser, instruction, landmarks, avoid):
    """Constructions found by the twenty-seventh round's look at the tuning set's failures (batch 82, ids 8977-9174),
    tried on sentences in no instruction set."""
    result = parser.parse(instruction)
    assert (result.phrases, list(result.avoid_phrases)) == (landmarks, avoid)
