"""The offline instruction parser: reads the instruction's own structure, no model.

1. Words. The text is cleaned (list markers, bullets, line breaks, labelled steps ('start - X; end - Y') and arrows
   become steps, chat shorthand is spelt out, typos of the catalogue's words are corrected) and cut into cue tokens
   (lexicon.CUES: connectives, subordinators, negations, prepositions, verbs) and words; the catalogue serves as a
   lexicon of nouns, so 'stop' in 'bus stop' stays a noun.
2. Clauses. Sequence steps ('then', sentence ends) hold clauses, cut at commas or 'and' before a verb and at
   subordinate markers ('after', 'before', 'once', 'on the way to'); a fronted subordinate clause ends at its comma
   ('After the gate, the fountain'). Clauses hold noun phrases cut at verbs, prepositions, directions, distances
   and filler; a phrase keeps its modifiers and its relation to another object, which becomes its qualifier
   ('bench' + 'near the statue', 'the booth across the road from the kiosk', 'the last kiosk before the gate'). A
   relative clause about a landmark only describes it ('the kiosk that sells papers'), one about a surface
   describes the way ('the trail that runs past the hut'). 'X or Y' takes X; a correction ('no wait', 'I mean')
   replaces the landmark just named; a 'there is' clause introduces landmarks that 'there', 'it', 'the latter'
   refer to (and that are the route when nothing else is). A phrase is
     * a surface to keep to when its head is one ('along the dirt trail', 'cross the lawn');
     * a landmark to avoid inside a negation's scope ('avoid', 'stay away from', 'without passing' reach to the
       clause's end; 'not', 'rather than', 'instead of' to the next comma), or before 'is off limits' / 'should be
       avoided'; 'stay away from it' avoids the phrase just read, and what is avoided is never visited, except
       that "don't stop at X" lets a later 'go past it' visit X and "don't pass X before Y" only orders X after Y;
     * the goal marker when it names the goal ('your destination', 'final stop'); it pins its clause's landmarks to
       the end of the route;
     * completed from the last phrase when it is 'the blue one' or 'the third'; 'the statue, the bronze one' and
       'not the white one, the green one' refine the landmark they follow instead of adding one, and a describing
       clause ('It's next to the fountain', ', which is beside X') adds to its qualifier;
     * otherwise a landmark, with a role: a start ('from X') before what is passed ('past X') before the goal.
3. Order. Within a step, a clause led by 'after/once/passing/via' goes before the clause it hangs on, one led by
   'before/on the way to' after it (a fronted or comma-enclosed subordinate clause hangs on the next clause,
   otherwise on the one before; 'stop when you see X' makes X the main clause; 'having first' goes before the
   clause it follows; a subordinate clause naming only landmarks already read anchors its host: 'and the fountain
   after the statue' right after the statue; 'take me there after X' puts X before what 'there' names; a
   trailing 'and pass Y' after a clause going to X passes Y on the way; a position word after a list item places
   that item: 'the fountain last, the statue first, and the kiosk in between'). Across steps, landmarks follow in
   sequence except that a step marked 'first'/'before that' goes before the previous step ('before both of those':
   before all of them), one marked 'on the way'/'to get there' before the previous step's goal, a pinned goal
   stays last, and 'in reverse order' reverses its step. A landmark mentioned
   again straight after itself ('go to the gate. From the gate, ...') counts once, and a later bare mention of a
   pinned goal ('then to the car' for 'the blue car is where I parked') is that goal, unless it was the start
   ('begin at the bus stop, ..., finish at the bus stop' is a round trip).
4. Also (issue 13's third round): an aside between commas keeps a negation going ('do not, however, go near X'); a
   negation ends at a purpose ('to get to'), at 'and to go', at 'as you head' and, between commas, before a
   preposition naming where to go; "don't go there" avoids what was just named. A verb after 'and' or 'to' taking an
   article takes a thing ('and fill up the bucket', 'to catch the bus'); things ('a photo of the mill'), generic words
   however described ('a sunny day'), speeds, subjects that are no landmark ('the bus leaves at five') and what
   happens 'while I wait at X', after ', otherwise' or in an 'unless' clause name no place of the route. An appositive
   ('the booth, the phone booth') refines the landmark; a bare mention of a landmark a 'there is' clause presented
   takes its description, and 'them' is all of that clause's list. '..., stopping at X' is a stop on the way; a
   clause naming only a start goes first in its step; 'swap those' after a one-landmark step reverses the steps
   before; 'the gate after the fountain, and the fountain after the kiosk' chains the pairs.
5. Also (the fourth round): 'X follows Y' and 'X precedes Y' order as 'after' and 'before' do, 'ahead of (that)' as
   'before (that)'; ', just X' / ', only X' ends a negation (X is gone to); a landmark 'on' or 'along' a way ('the
   kiosk on the pavement') names the way there, not a qualifier.
6. Also (the fifth round): position labels ('the kiosk is stop number two', 'the first is X', 'the fountain is the
   second one', 'with X in between') order the route when every landmark has one; 'X following Y' is 'after'; ',
   having first X' after a then-chain goes before its sentence's first step; a trailing ', backwards' reverses; 'is
   just before it' and 'should be visited last' are said of the clause's subject; a purpose ends at its verb ('to
   reach X you must first pass Y'); a negation without punctuation ends where a new request begins ('dont stop at X
   just go to Y'); ', but if ... instead' gives a fallback; 'head towards X, but stop at Y' makes X a heading; 'from
   X to Y and back again' returns to X; 'getting dark' describes nothing; 'the busy kiosk' keeps its state word.
7. Also (the sixth round, on a batch written blind to the parser): a label before its landmark ('stop number one is
   X', after a comma or semicolon too) and 'X comes in between' are positions; 'wait, the red one' corrects; 'X
   isn't the goal', 'X is not where you stop' avoid X; a later sentence naming only where to start starts the
   route ('... the gate. Start from the hay bale.'), moving a landmark already read; possessive determiners
   ('their', 'his', 'its') are articles; an object's part names the object ('the roof of the cabin'); what a verb
   gives a person is no place ('take him these nails'); "X's V-ing" is 'X is V-ing'; a thing is one in the singular
   or the plural; 'the trail over the hill' is one surface.
8. Also (the seventh round, on two batches written blind to the parser; lexicon.clean_text reads these from the
   text's structure before its words): a nickname glossed by an object's name is that object ('the Lollipop, the
   green signpost', "Nessie, that's the grey fountain", 'the statue we call the Headmaster'); a reason or a purpose
   after a stop ('the kiosk to pick up the paper', 'because the dog needs a drink', 'so the ranger can check it',
   ', where the bus comes', 'for juice') names no place; a vague 'thing' or 'one' named after it is the named
   object with its colour, size and material ('the big blue thing, the solar array'); what is carried ('take the
   crate to X') and what a person has or wears ('the lady with the dog by X') are no place, nor is what a thing
   is at ('the treasure lies at X': X); numbered items go in their numbers' order and a list after 'reverse order:'
   or 'backwards:' is reversed; exclusion labels ('Excluded:', 'Keep-out:', 'X - avoid') avoid; 'or no' corrects;
   a restatement ('the slide the orange slide') and a stutter count once; homophones ('gait', 'straw bail') are
   their objects; 'keeping wide of', 'kept away from', 'not be allowed near' avoid; 'is the kiosk open?' names the
   kiosk; a remark on who is there (", someone's in it") is no visit; parenthesised asides naming no object go.
9. Also (the eighth round, on two more batches written blind to the parser): people's aids, animals, days and
   seasons name no place; a thing left, dropped or lost somewhere and then fetched keeps its place ('I dropped my
   gloves by the bin. Fetch them': 'gloves by the bin'); arrow signs and pictographs (an arrow emoji, a pin, a
   flag) are arrows or nothing; 'halfway between X and Y' is a relation; 'N: X', 'WPN=X' and 'X is (N)' number the
   stops; 'come back to where you started' returns to the start, 'back to them' to the last ones; 'skip it' and 'no
   need to visit them' avoid what was just named, and 'X is not the goal' avoids X before the goal's own sentence;
   what happened to a thing, told in the past ('the signpost blew down', 'my bike broke down by the gate', "the
   fountain's been drained"), sets the scene; 'of the two cabins, the smaller one' and 'the smaller of the two
   cabins' are 'smaller cabin'; a negated question ("can't you just go to X?") asks for X; 'dest:', 'pts:',
   'excl:' label stops and exclusions.
10. Also (the ninth round, two more blind batches): crews, guests and other groups, and the robot named as the
   subject ('the vehicle shall proceed to X'), name no place, nor does a relation to no object ('on a bearing of
   040') or to people coming along ('w/ the kids'); 'shall be avoided' and 'shall not be approached' avoid; a
   request reported ('the ranger said to avoid X') is the request; chat edits ('\n*kiosk', 'EDIT: the gate',
   'nvm, the cabin') correct; a few French and Spanish connectives and 'rn', 'xD', 'w/' are read; an adverb
   before a participle stays in the name ('the freshly painted gate'); 'lastly, after X, Y' is ordered by the
   'after'; 'station 1 is X' labels; 'watching out for' avoids.
11. Also (the tenth round, two more blind batches): in an instruction naming the park's objects, a sentence that
   names none of them and asks to go nowhere is context ('The rain has stopped.', 'Any questions, ask Tom.'), and a
   title before a colon ('Perimeter check:') names no place; 'on the way back to X, stop at Y' stops at Y before
   the return; 'whichever X is nearer Y' is 'X nearer Y'; formal passives ('is to be reached', 'the robot parked
   at X'); Markdown tables, JSON-ish objects and 'key=value' labels are read as the lists and labels they hold; a
   'tell them' says, it visits no one; 'the latter' of a list presented in an earlier sentence takes its place
   there; a few German connectives.
12. Also (the eleventh round, two more blind batches): in a sentence that names the park's objects, a phrase naming
   none is a place only where the way's words put it (a preposition or verb of going, a sequence or order word, a
   list of places it continues) or where it is does ('the keys by the bench'), else it is what the request is
   about ('count the coins', 'tell her I am late'); a negation ends at 'while you' / 'as you' / 'while driving' and
   at a clause with its own subject ('don't stop at X, your goal is Y'); 'X + Y' is a list; 'label = value' steps
   take the sequence, order, stops and final-destination labels too; 'Step 3: X. Step 1: Y.' is ordered by its
   numbers; 'finish back where you started' returns to the start; 'detour around X' avoids X; a fallback may
   follow 'and', stand in parentheses or open with 'in case', and ends at 'instead' when the route goes on; a
   capitalised name (with or without 'Mr.', 'Dr.') before 'at / by / near the X' is a person there; non-native
   ', after to Y' and ', after you must arrive to Y' go on to Y; 'X is your second' is its second stop; 'there are
   two tanks; go to the smaller of the two' is the smaller tank; a landmark named again, less exactly, only as what
   a 'before' / 'after' clause hangs on ('before that the yellow slide, and before the slide the post') is the
   earlier one, which moves to the anchor's place; 'the slide, yeah the orange slide' says it more exactly; 'stop
   at the last one' after a list of single places is the list's last; a sentence opening 'change of plan' / 'new
   plan' replaces all that came before; in '..., and when you see X, stop', X is where it stops; 'by the time the
   sun sets' and 'until the gardeners finish' are times, no place.
13. Also (the twelfth round, two more blind batches): a word cut off and said again ('the sta- statue', 'hay— hay
   bale') is said once; a name repeated word for word while the speaker finds the next words ('the statue, the
   statue, yes the grey one') is one landmark, unless an order word follows ('..., statue first'); 'I misspoke',
   "I've got that wrong", 'my bad' correct; "X's" before 'off', 'not', 'still', 'now' is 'X is'; avoidance said
   after the landmark ('Fountain: avoid', 'the cabin can be skipped', "the hut isn't the goal this time"); 'the
   second bench past the fountain' and 'the first kiosk you come to after the gate' are one landmark counted from
   another; a noun right after 'and' / 'then' / a comma and before 'them' / 'it' is a verb ('bin them'); a
   negation ends at '..., the last stop is X' as at other clauses with their own subject.
14. Also (the thirteenth round, two more blind batches; lexicon._formats and lexicon._READ_AS read these from the
   text's form before its words): a ticked box ('[x] statue') is done, an open one ('[ ] kiosk') a stop; Markdown
   emphasis and headings go; a label on its own line takes the bulleted list under it ('avoid:\n - cars'); CSV
   lines are the table they stand for, and a table's row code ('| A | red post |') labels its row; codes for the
   stops ('A = X, B = Y', 'Legend: A X, B Y', 'CP1 X', 'WP2 -> Y', 'checkpoint one: Z') are read as their stops, in
   the codes' order or in the order of a later list of codes ('Drive C, then A', 'Sequence B-C-A'), and a later
   'finish at CP1' goes back to it; a timetable ('At 14:30 X. At 14:00 Y.') is in time order; a demonstrative
   before another catalogue name of the object just named ('the small fountain ... circle that water feature') is
   that object; words texted without vowels ('th blck gte', 'hy bl') are the catalogue, colour, size or surface
   words whose consonants they keep (beside an article or a name, a colour before a noun or the name the two make
   when several fit); a question offering a choice and its answer ('Q: X or the yellow one?\nA: The yellow one')
   is a correction; avoidance said as a preference ("I'd prefer it if you stayed clear of X", "I'd be happier if
   you kept your distance from them"), 'X excluded' and 'no stopping at X' (with 'roll past it' a visit) avoid;
   "don't go to X before it" only orders; 'change that:' replaces the plan; 'on the return leg to X' is 'on the
   way back to X'; 'at the front of the list', 'bringing up the rear', 'at the very start' rank; 'that's bronze'
   is a colour; a state word before a colour stays in the name ('the busy yellow kiosk'); a person waited for or
   met by name ('wait for Lisa there') is no place.
15. Also (the fourteenth round, 2026-12-21, two more blind batches; general readings of sentence structure rather
   than phrases): a glossed nickname stands for its object wherever the text uses it ('Our name for the blue booth
   is the Tardis. Drive to the Tardis'); a sentence telling what someone does or did, its subject naming no park
   object ('the shepherd sleeps in the hut', 'Tom sold ice cream at X'), sets the scene, and a habit asked for ('My
   gran always walks from X to Y. Do her walk.') is the route; when something happens ('on Saturdays', 'most
   afternoons') is no place; scene-setting said the other way round ('Behind the cabin sits a blue sign') presents
   its object, and a bare or demonstrative mention with the same last noun is it; stops ranked out of their order
   in the text ('X last and Y first; Z in the middle', 'X comes second, Y first', 'Number three: X', 'X closes the
   route') are put in their ranks' order, unless a sequence goes on after them; a return said as one ('finish back
   at X', 'come back to X at the end', 'X again') is a visit of its own, even of a pinned goal; 'with the tank
   behind it' keeps its pronoun, while 'then the car parked beside it' is beside the stop just named; a
   sentence-long 'actually, make that X and Y' replaces the whole list before it, as does 'but change of plan:'
   mid-sentence; 'do them backwards' reverses; '..., the green one is where you finish' ends a negation; fallbacks
   'should X be shut, Y will do', 'unless ..., in which case Y' and ', but if it's shut ...'; 'from the gateway'
   right after 'the green gate' is that gate; a vague thing described by what it does, then named, is the named
   object; the robot named between a verb and its way ('keep the robot away from X', "make sure it doesn't go near
   X", 'send it to X'), 'leave X alone' and 'nowhere near X'; a person's looks ("I'll be the one in the red coat"),
   trades and roles name no place; 'X must not come before Y' orders; 'the larger cabin' has the head 'cabin'.
16. Also (the fifteenth round, 2026-12-21, three more blind batches: errands mixing places with the things of the
   errand, terse texting): an unknown verb opening a clause before an article, also after a title's colon, is an
   activity ('fill the jerrycans at the tank', 'Final job: lock the padlock on the gate'): an object of it that
   names no park object and is placed by a relation is a thing, the place the relation's ('pay the barn a visit'
   keeps the barn; a third-person verb, 'nobody answers the door', opens no activity); 'return' and 'drop' before
   an article take a thing as 'bring' does ('return the gauge to the shed'), a catalogue object staying a place;
   the first thing a story leaves somewhere ('I think I left my thermos at the hut - silver, with a dent', the
   leaving verb anywhere in the story's sentence) is what a later 'fetch it' / 'get them' fetches, with its place,
   whatever the story said after it; in lexicon.clean_text, three or more names joined by slashes without spaces
   list them ('red car/white car/gate'; two, 'the kiosk/booth', are alternatives), a rank written as a number
   after an item is the rank ('RED CABIN 1ST, GREEN TANK 2ND'; not 'the 2nd bench'), and '#3' opening a list item
   numbers it as '(3)' does. The place filter (place_filter.UnknownWords) now also judges words outside its
   tokenizer's vocabulary that are spelt like no catalogue word ('croissants', 'squeegee'), not misspelt names.
17. Also (the sixteenth round, 2026-12-21, on the errands of batch 69): a thing left somewhere keeps its place when
   the story is told in the perfect ("I've left my glove at X"), by someone named ('Jo left the ladder at X'), in a
   relative clause ('fetch the axe Tom left at X') or after the request ('fetch my glasses? I left them on X'), and
   a sentence that only says 'Fetch it.' asks to go there; in such a story 'after fixing the hinge' is a time. A
   phrase naming no park object at, on, in or between a catalogue object ('the balloons at the slide', 'the shelf in
   the hut') is a thing there, unless a way's word leads to it ('through the gap in the hedge'); errands and events
   ('cabin inspection', EVENTS), the people met (PERSONS) and the things carried (THINGS) name no place; who or what
   is waited for ('wait there for the vet's truck') and 'the keys are under the mat' (no park object) name none;
   what someone does after a landmark's noun ('at the sign board fixing the lettering') is no part of its name;
   'come back to where you started' returns to the start with sentences after it; 'keep off X, the orchids are
   flowering' ends the negation at the remark; 'the statue that is white please' is 'white statue'; 'the three
   tanks - green, white, grey' are single tanks; 'X and Y are both off limits' avoids them; a day at a clause's end
   ('Keep-out today:') and 'half past', 'by a quarter to five', 'by eleven with ...' are times.
18. Also (the seventeenth round, on the errands of batches 71 and 72): a story of something left is told after a
   speaker's name ('Sam: Jo left her umbrella in X'), after a greeting when its sentence has a leaving verb
   ('Excuse me, my daughter left her hat on X'), without its subject ('forgot my sunglasses at X'), after 'I think',
   in "I've gone and left", and by a described subject ('my little girl left her teddy at X'); the thing it left is
   what 'get them' fetches, before the people of a story. What a landmark is 'with' is brought there when it is an
   errand or a container's load ('the archway with the delivery', 'the stall with a box of cupcakes'). A thing's
   word that the catalogue also has ('box', 'crate') with no catalogue word before it and no way's word leading to
   it is carried ('bring the cool box', 'leave the box at the tower': the tower), not the phone box. A plural group's
   members named after it in its clause are its stops, the group none ('the two cabins, the red one first').
   'On your way back, stop at X' stops after the last place; 'on the way back to the gate' returns to the gate
   named earlier as 'the green gate' without moving it. Fallbacks: ', and if it isn't, try X', ', and should it be
   fenced off, X will do', and in a fallback 'stack it by X' describes nothing. 'Stop 3 is X' and 'number three is
   X' rank; a remark between dashes or after a comma with a contracted 'is' ("the ladder's loose") names no place;
   praise ('the famous sculpture', 'a lovely stall') is no part of a name.
19. Also (the eighteenth round, on batch 73 and older families): a 'via' sentence after a step that only says where
   to start is passed after the start ('Start: bus stop. Via: signpost.', 'origin X; via Y; goal Z'), not on the way
   to it. A landmark said again more exactly replaces the first saying: a size said two ways ('the big one, yeah
   the large fountain'), a name said whole ('the hay, the hay bale'), a sentence of the name alone ('then the
   kiosk. The red kiosk.', 'the gate... white gate.'), and 'sorry' between two names ('the solar panel sorry the
   solar array'); 'hmm no, change that to X then Y' replaces the sentence before. 'The shed can wait till
   tomorrow' puts a place off to another day: no stop, not avoided. What is told before a sentence that opens
   with 'anyway' is a story when the request after it names a place. What a job checks on an object (its lights,
   seats, latch, the planters) names no place. A sentence of 'Backwards today' reverses the list before it, and
   'drive the route X, Y, Z' lists the route. In a negation's scope, a phrase naming no park object read past a
   comma after the avoided landmark, in the same sentence, is a remark ("stay away from X, the ground's soft
   there"), nothing to avoid.
20. Also (the nineteenth round, on batch 74, a new writer's realistic mix): a speaker introducing themself by where
   they work ("Hi, it's Jen from the riding school") names no place; the faults a check looks for and the kit of a
   job (holes, wire, a lid, gear, a pipe), 'someone else', the scouts and a person named after 'from' name none;
   'belongs' is a verb; 'mad busy' is a state; 'under any circumstances' without a comma stresses; a surface's
   state told as a remark ("stay on the path, the gravel's muddy") names no landmark; numbers after the items ('phone booth (2), statue (1)') rank them, and a numbered list is the one
   unbroken run of numbers that counts from one ('... before 2. (2) X, (1) Y, (3) Z'); 'visit them in the reverse
   of that order and end at X' reverses the list before it and keeps X last; 'full stop' said aloud ends a
   sentence; 'and record video as you go' after a landmark says how, not that the landmark is on the way; and
   something of the whole park ('a calendar of the park') names no place.
21. Also (the twentieth round, on batch 75, a new writer's mix of tickets, checklists, forwarded messages and
   changes of mind): the sender of a forwarded message ('Forwarded from Anja:') and a name doing something ('Ines
   takes over at 4', 'Colin will bring the feed') are people; a ticket's or job card's summary of the fault ('Ticket
   3390, 15:20: cistern overflow.') is dropped when it asks nothing and the request after it names its places
   again; a part read or checked on a landmark ('water tank gauge', 'gate padlock', 'the tank level') stands for
   the landmark; a landmark reported done in a sentence of its own ('gate locks done.') is off the list; 'the cabin
   thing, the red one' is the red cabin; 'the cabin, the smaller of the two' is the smaller cabin; 'hmm no' or 'um,
   no' corrects the stop before it; 'then shelter in the cabin' is a verb; what someone is told ('tell the ranger
   that the slide is broken') is a message, not a request; a couple and dog breeds are no places, and hand tools
   (a hay fork, a shovel, a crowbar) are things.
22. Also (the twenty-first round, on batch 76, an ordinary week of a park's users): a clause after a comma that
   tells what goes on with a thing or a person ('go to the hut, the key is under the mat', '..., the tractor is
   coming through', '..., the driver forgot his keys on the bench') is why, not a stop, until a 'then' or 'and'
   takes the route up again; a point of the way that is filler on its own ('at the fork, turn left') places a
   landmark named just before it ('the signpost at the fork', 'the sign at the crossroads'); what a carried thing
   is for ('take the leaflets for the summer fair to ...'), what a check looks for ('chek the fountain for
   leaves') and what to meet someone there with ('meet me there with the shopping') are no places.
23. Also (the twenty-second round, on batch 77, a new writer's realistic mix): a sentence that only tells where a
   thing is ('My coat is in the blue car.'), with a later 'bring it' / 'fetch it', is a story of a thing left
   there, fetched with its place ('coat in the blue car'); a hurt ankle or knee, a vest worn, a pretzel or a
   magazine bought or handed out are things, and a drill a crew runs is an event: no places.
24. Also (the twenty-third round, on batch 78 and then batch 77): a thing that fell somewhere was left there ('I
   think my glasses fell near the statue. Fetch them'), and 'maybe' / 'perhaps' between a thing and its place keep
   them one phrase ('my keys maybe at the shelter'); 'fetch it for him' brings the thing, 'him' is no one to visit;
   fetching the left thing ends the story, punctuated or not; a sentence telling where a thing is ends at its comma
   too, its subject's words are no verbs ('My walking stick is by X, ...'), and lexicon.clean_text no longer turns
   it into a stop when a later 'bring it' fetches it ('The toolbox is in the shed. Bring it to X'). A state after
   'check whether' / 'see if' ('whether the gate is closed') and a fault the sentence then asks to look at ('the
   sign is broken, go look at it') are no avoidance; in a remark after an avoided place, with its own 'is'
   ("don't go past X, the ground is wet around it"), 'it' is no visit; '..., the pump needs fixing' is why. 'the
   west gate' keeps its compass word; 'not the blue one, the red.' refines with a colour alone; "he's the tall one
   with the umbrella" is a person's looks; a thing's word the catalogue lacks is carried whatever is before it ('the
   water bottles'); 'im' is "I'm"; a bottle, a bike and a stick are things.
25. Also (the twenty-fourth round, on batch 79): 'end' after a possessive or a compass word ('at the north end',
   'at our end') is a part of the park, not 'end at'; what has run out ('we've run out of tables') names no place,
   and a sentence that only tells what has happened to a landmark ('The stall has run out.') sets the scene; a
   comma said aloud ends a clause; 'the smaller one of the two' is 'the smaller of the two'; a four-letter typo
   standing alone as a list's item is the one catalogue word it is one letter from ('hut, bael, tank'); a thing's
   word after a catalogue noun, as a carrying verb's object ('take these bin bags'), is the carried thing, not the
   noun's verb; "don't go that way" avoids as "don't go there" does, and after "there's a branch across the trail
   by the cabin" it is the cabin; 'route round it' avoids; a subject of no park object's words glossed between
   commas or dashes by a catalogue name ('That tall drum on stilts - the water tower - is ...') is that object;
   'take them both' after a story listing two places takes both, not the people at the last; 'lost her teddy, she
   thinks she dropped it near X' is the teddy near X; a speaker's opener ('Right, so ...') before a story keeps it
   a story; "he's parked behind the car" places him, 'parked' no part of a name.
26. Also (the twenty-fifth round, on batch 80: one day's requests in two parks): a job's title heading the request
   ('PV panel check: ...', 'Gate hinge job.', 'Light pole fault near the guidepost.') names the job, and is dropped
   when the request goes on to name one of its objects; a title reporting the job done ('Solar panel washing
   done.'), a stop reported done before 'now' ('Did the fountain. Now ...') and the speaker's own work that 'after
   that' waits for ('I'm emptying the bins round the statue. After that ...') are no stops; a message's title of no
   park object ('BBQ update:') and a forwarded mail's '>' say nothing. A thing said to be somewhere and then
   fetched keeps its place in more of the ways a story tells it: 'left' with no subject, a passive ('a coat was
   left at X', 'will be left at X'), 'one of our pupils left', 'kicked a ball behind X', a teller ('the kid says
   they ...'), a greeting before it ('Hi team, ...'), 'lost a lunchbox! Lily thinks she left it at X', 'lost his
   glove. He thinks it was by X', 'fell out of my apron somewhere by X', 'Need ice. It's in X', 'take it to Y' as
   the fetch, and 'dropped my car keys' (the keys, not the car's verb). The things of a job name no stop: 'bins full
   at both', 'bin bags dropped at both', 'for the cash box', 'till I come with the van', 'as a marker', 'in circles'.
   The offline backend then drops the landmarks this parser reads that name no park object it knows and that a
   learned filter finds unlikely places (language.place_filter).
27. Also (the twenty-sixth round, on batch 81: job sheets, radio calls, reports of work done): a report listing
   stops done before the request ('Checked the cistern and the PV panels this morning. Now ...', "I've done the
   bins at X and Y. Next, ...") names none of its stops; a job sheet's labelled title ('Task: meter reading.', 'Job:
   fence check (north paddock).') and a radio call's header ('Ranger to unit three, ...') name no stop; 'mind the X'
   avoids a park object; 'last seen near X' says when, it pins nothing last, and after 'lost her hat' places the
   hat; 'if it's been moved' gives a fallback; a wish reported with its verb ('the kids want to see X', 'would like
   to visit X') is the request; 'the gate, the green one, by the bales' places the refined gate; a name before
   ", she's at X" is the person there; ", they're fixing the roof" (no park object) is what people do there; 'tell
   the guy at X his van's ...' says the message; 'sorry to bother', 'call in at X' (a stop), 'whichever's closer',
   and a paddock is a surface.
28. Also (the twenty-seventh round, on batch 82: a busy weekend's park users): an errand handed to a show's or a
   wedding's role ('the steward at X', 'the usher by X', 'the director') goes to the place, not the person; a thing
   that came to rest somewhere and is fetched ('my son's kite came down near X', 'our frisbee landed by X', 'my keys
   fell out at X', 'we lost the frisbee it went over by X') is a thing left there, as is one dropped or left
   'somewhere near X' (a thing lost somewhere near X is not: X is where to look); after the place, ', it's a small
   pink one' describes the thing; 'get my phone i left it on X' needs no stop between; a verb after 'left his'
   ('his walking stick') is the thing left; 'theyre' is "they're"; a round's title ('Bin round: X, Y, Z') names the
   job at the stops listed; ", he'll be sitting on the bench there" says where at the stop a met person waits; and
   what a person wears ('a little boy in a yellow raincoat') is no place.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field

from kiterunner.language.extractor import InstructionParse, Landmark, LandmarkExtractor, normalise_phrase
from kiterunner.language.lexicon import (ARTICLES, CLOCK_TIME, COLOUR_WORDS, CUES, DIRECTIONS, DISTANCE, END_WAYS,
                                         EVENTS, FILLER, GENERIC, GIVE_VERBS, GOAL, GOAL_WORDS, NO_PLACES, ORDINALS,
                                         PARK_NOUNS, PARTS, PATH, PERSONS, RELATION_CUES, SIDE, SIZE_WORDS, SPEED,
                                         START, SURFACES, Speller, TASK_WORDS, THINGS, THING_VERBS, TOKEN, VERB_ROLES,
                                         catalogue_lexicon, clean_text)

# Relations inside a noun phrase ('statue on the pedestal'); as a phrase's first word they act as prepositions.
_RELATIONS = {"near", "next to", "beside", "in front of", "close to", "behind", "opposite", "facing", "on", "by",
              "under", "beneath", "below", "underneath", "with", "of", "across from", "in", "alongside", "between",
              "halfway between", "midway between",
              "beyond", "nearest", "closest to", "nearest to", "closest", "furthest from", "farthest from",
              "nearer", "nearer to", "closer to",
              "right next to", "to the left of", "to the right of", "on the left of", "on the right of", "left of",
              "right of",
              "parked by", "parked next to", "at", "overlooking", *RELATION_CUES}
# 'the path through the trees', 'the trail over the hill': one surface
_SURFACE_RELATIONS = {"through", "around", "over"}
# A relation left without its object at a phrase's end ('the bench near'); 'at the end of the path' is whole.
_DANGLING = {r for r in _RELATIONS | _SURFACE_RELATIONS if not r.endswith(END_WAYS)}
_DESCRIBERS = {"it's", "it", "which", "that", "that's", "which's", "they're", "they", "this"}
_COPULAS = {"is", "are", "was", "were", "be", "been", "being", "looks", "seems"}
_FAULTS = {"broken", "stuck", "flooded", "locked", "blocked", "repair", "order"}  # 'is broken', 'is out of order'
_MENDING = {"look", "fix", "repair", "mend", "see", "sort", "photograph"}  # 'go look at it', 'fix it'
_COMPASS = {"north", "south", "east", "west", "northeast", "northwest", "southeast", "southwest"}
_UNSURE = {"maybe", "perhaps", "possibly"}  # round 23: 'my keys maybe at X': where, unsure
# round 24: verbs whose object is carried ('take these bin bags to X': bags, no verb 'bags' of the bin)
_CARRYING = THING_VERBS | {"take", "taking", "carry", "carrying", "move", "moving", "leave", "drop", "return"}
_GREETINGS = {"hi", "hello", "hey", "dear", "morning", "afternoon", "evening"}  # round 25: 'Hi team, ...'
_OPENERS = {"right", "ok", "okay", "so", "well", "alright", "now", "um", "erm", "hmm"}  # round 24: 'Right, so ...'
_PARKED = {"parked", "stopped", "waiting", "sat", "stood", "stationed", "camped"}  # 'is parked by X': where it is
_OWNERS = {"our", "your", "their", "my", "his", "her"}  # round 24: 'at our end': whose part of the park
_AUXILIARIES = {"have", "has", "had", "having", "is", "are", "was", "were", "be", "been", "do", "did", "does", "can",
                "could", "will", "would", "should", "must", "may", "need"}
# 'is', 'stands', 'located' between a relative pronoun and a relation: 'the bench that is located near the gate'
_BEING = {"is", "are", "'s", "stands", "sits", "lies", "was", "located", "situated", "standing", "sitting", "lying",
          "placed", "found", "painted", "coloured", "colored"}
_BEFORE_ALL = {"before both of those", "before all of those", "before all of that", "before all that",
               "before all of them", "before both of them", "before both", "before all of these", "before all this"}
_LOCATIVE_VERBS = {"faces": "facing", "face": "facing", "overlooks": "overlooking", "overlook": "overlooking"}
_OBJECT_PRONOUNS = {"you", "me", "us", "him", "her", "them", "it"}
_NUMBER_WORDS = {"two", "three", "four", "five", "six", "several", "many"}
# what a subject that is no landmark does ('the bus leaves at five', 'after the rain stops'): it names no place
_EVENT_VERBS = {"leaves", "arrives", "departs", "opens", "closes", "starts", "begins", "finishes", "stops", "ends"}
_COUNTED = {"first", "second", "third", "fourth", "fifth", "last", "final", "next"}  # 'the third tree after the gate'
_COUNTED_FROM = {"before", "after", "past", "beyond"}  # 'the third tree past the gate': counted from another
_ROUTE_POINTS = {"checkpoint", "waypoint", "waypoints", "origin"}  # 'proceed to checkpoint kiosk'
_COUNTS = {"both", "all", "several", "many", "some"}  # a number is kept: 'the two benches'

_RELATIVES = {"that", "which", "where", "who"}
# 'It's past the bench', ', which you'll find right after the gate': the place named comes on the way
_PLACING_RELATIONS = _RELATIONS - {"of", "with", "at", "in", "on"}  # those that can describe a landmark apart
_ON_THE_WAY = {"past", "after", "right after", "just after", "just past", "right past", "beyond"}
# Verbs never part of a name ('after kiosk go fountain' is no 'kiosk go fountain'; 'car park sign' is one).
_NEVER_NOUNS = {"go", "goes", "proceed", "continue", "come", "get", "reach", "find", "see", "approach", "move", "drive",
                "head"}
# A condition naming one of these gives a fallback plan ('if the kiosk is closed, ...').
_FALLBACK_WORDS = {"instead", "busy", "closed", "blocked", "shut", "locked", "full", "crowded", "missing", "gone",
                   "moved", "removed"}  # round 26: "if it's been moved, try the shed"
# A story told around the request: its subject and past-tense verbs ('I parked', 'we got lost').
_SUBJECTS = {"i", "we", "he", "she", "they"}
_PERFECT_SUBJECTS = {"i've", "we've", "they've"}  # a subject with its 'have': "I've left my keys by the gate"
# between a landmark and its restatement ('the slide, yeah the orange one')
_SAME_SIZE = {"big": "large", "little": "small"}  # sizes said two ways
_AFFIRMATIONS = {"yeah", "yes", "yep", "yup", "right", "i mean", "that is", "namely"}
_PAST = {"left", "got", "lost", "saw", "went", "came", "forgot", "found", "took", "put", "had", "was", "were", "met",
         "sat", "ran", "drove", "dropped", "parked", "passed", "visited", "walked", "sold", "slept", "stood", "kept",
         "bought", "told", "caught", "spent", "sent", "fed", "led", "hid", "rode", "wrote", "tied", "dug", "won",
         "lay", "sang", "swam", "flew", "camped", "played"}
# 'the fountain is off today, so skip it', 'no need to visit them': the one just named is left out
_LEAVE_OUT = {"skip", "scratch", "no need to visit", "no need to go to", "bypass", "miss out", "leave out"}
_TELLING = {"tell", "ask", "remind", "warn", "show", "give", "call", "text", "let"}  # 'tell them': said, not visited
_REPORTING = {"told", "said", "says", "asked", "asks", "wants", "wanted"}  # 'she said to go to the kiosk'
_GROUP_VERBS = {"gather", "meet", "wait", "eat", "sit", "stand", "play", "work"}  # 'the guests gather at the cabin'
_POSSESSIVES = {"my", "our", "his", "her", "their"}
_THINKING = {"think", "guess", "reckon", "believe", "suppose"}  # 'I think I left it by the gate': the story told
# 'I left my keys on the bench'; round 23: a thing that fell somewhere was left there ('my glasses fell near X')
_LEFT_VERBS = {"left", "dropped", "forgot", "lost", "misplaced", "blew", "fell"}
# past tenses that tell what happened to a thing ('the signpost blew down'), never a name's words
# Points of the way that are FILLER on their own ('at the fork, turn left') but place a landmark after it.
_CHECK_VERBS = {"check", "inspect", "search", "examine", "scan"}  # 'check the bench for litter': what is looked for
_WAY_POINTS = {"fork", "bend", "crossroads", "roundabout", "clearing"}
_STORY_VERBS = {"blew", "broke", "fell", "drove", "gave", "knocked", "took", "came", "went", "ran", "saw", "stood",
                "got", "built", "grew", "threw", "burnt", "burned", "collapsed", "crashed", "toppled", "flooded",
                "stopped", "started", "happened", "used"}
# Between 'it' and where it is: 'it should be near the fountain', "it's just past the gate"
# what someone does as a habit ('the shepherd always sleeps in the hut'); verbs that are a request, not a story
_HABITS = {"always", "usually", "often", "sometimes", "normally", "still", "never", "regularly", "also"}
_REQUESTING = {"needs", "wants", "asks", "says", "expects", "requires", "would", "hopes", "likes", "is", "was"}
# compared sizes and distances, which no object's name keeps for its noun ('the larger cabin' is a cabin)
_COMPARED = {"larger", "smaller", "bigger", "taller", "shorter", "nearer", "closer", "farther", "further", "largest",
             "smallest", "biggest", "tallest", "shortest"}
_RETURN_WORDS = {"back", "back to", "come back", "go back", "head back", "return", "returns", "returning", "again",
                 "once more"}  # around a revisit
_HEDGES = {"just", "right", "directly", "immediately", "should", "will", "must", "might", "may", "could", "be",
           "probably", "usually", "always"}
_HAVE = {"you've", "i've", "we've", "have", "has", "had", "having", "been"}  # 'after you've tidied the bench'
_GO_AND = {"go", "come", "try", "run", "pop", "nip"}  # 'go and sit on the bench': a verb follows
# ways one drives along: 'the kiosk on the pavement' names the way there ('the bench on the lawn' stays whole)
_LINEAR_WAYS = {"path", "footpath", "pavement", "sidewalk", "road", "trail", "track", "lane", "street", "walkway",
                "avenue", "boulevard", "promenade"}
_INSTEAD_FOCUS = {"just", "only", "simply", "merely"}  # ', just X' after a negation: X instead
_PLACE_HEDGES = {"over", "just", "right", "located", "situated", "somewhere", "probably", "directly"}
_BECOMING = {"getting", "becoming", "growing", "gets", "becomes", "grows"}
# how busy a place is, said before its name: 'avoid the busy kiosk' (said after it, it gives a fallback)
_STATE_WORDS = {"busy", "crowded", "quiet", "empty", "free"}
_STOP_VERBS = {"stop", "halt", "pause", "wait"}
_WHEN = {"when", "once", "as soon as", "whenever"}
_PIN_VERBS = {"end", "finish", "conclude", "wrap", "ends", "finishes", "finishing", "ending"}
# Position labels: 'stop number two', 'the first stop', 'the last is X'; 99 for the last, 50 for 'in between'
_POSITIONS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "first": 1, "second": 2, "third": 3, "fourth": 4,
              "fifth": 5, "last": 99, "final": 99, **{str(n): n for n in range(1, 10)}}
_CARDINALS = {"one", "two", "three", "four", "five", *(str(n) for n in range(1, 10))}
_COMES = {"comes", "goes", "is", "lies", "sits"}  # 'and the slide comes in between'
_GOAL_MODIFIERS = {"final", "last", "actual", "real", "ultimate", "end"}  # "isn't the final destination"
_POSITION_NOUNS = {"stop", "place", "destination", "visit", "waypoint", "point", "landmark", "location", "drop"}
# A sentence opening with one of these asks to go somewhere (see _context_dropped).
_GOING = {"go", "head", "walk", "drive", "move", "proceed", "continue", "take", "bring", "lead", "roll", "return",
          "travel", "ride", "navigate", "carry", "follow", "guide", "steer", "cruise", "trundle", "wander", "advance",
          "pop", "nip", "hop", "zip", "dash", "stroll", "jog", "amble", "turn", "bear", "veer", "make your way"}
_COURTESIES = {"please", "kindly", "ok", "okay", "now", "so", "and", "robot", "hey", "hi", "right", "alright"}
_BIDDING_CUES = {"seq", "after", "before", "before_ref", "first", "way", "lead", "pin", "neg", "negshort"}
_PLACING_CUES = {"way", "pin", "first", "before_ref"}
_CLAUSE_STARTERS = ("verb", "after", "before", "seq", "lead", "neg", "negshort", "offneg", "first", "way", "pin",
                    "before_ref", "but")


def _plural(name: str, lexicon_words: set[str]) -> bool:
    """Whether a landmark phrase names several ('the hay bales'), by its last word's '-s' or '-es' plural."""
    last = name.split()[-1]
    return last.endswith("s") and (last[:-1] in lexicon_words or last[:-2] in lexicon_words)


def _activity_before(tokens: list[tuple[str, str, int | None]], i: int) -> bool:
    """Whether an unknown verb's words, after an 'and', come just before token i ('and record video as you go')."""
    j = i - 1
    while j >= 0 and tokens[j][1] in ("word", "drop"):
        j -= 1
    return j >= 0 and j < i - 1 and tokens[j][1] == "and" and tokens[j + 1][1] == "word"


def _is_thing(word: str) -> bool:
    """Whether a word names a thing (lexicon.THINGS), in the singular or the plural ('bird' as 'birds')."""
    return word in THINGS or word + "s" in THINGS or (word.endswith("s") and word[:-1] in THINGS)


@dataclass(eq=False)
class _Mention:
    """A landmark phrase as read: its words before the relation (name), the relation (qualifier) and the noun it
    is about (head, for 'the blue one')."""

    name: str
    qualifier: str
    head: str
    role: int = GOAL  # START, PATH or GOAL, as read
    soft_avoid: bool = False  # avoided only as a stop ('don't stop at X'): a later way past it visits it
    presented: bool = False  # introduced by a 'there is' clause ('there's a bench behind the statue')
    position: int | None = None  # the place in the route a label gives it ('the kiosk is stop two')
    sentence: int = 0  # the sentence it was named in
    bidden: bool = False  # its sentence opens with a request to go ('Then the windmill.', 'Drive to the barn.')
    cued: bool = False  # a preposition, verb or word of the way placed it on the route
    again: bool = False  # said as a return ('back at X', 'return to X', 'X again'): a visit of its own

    @property
    def phrase(self) -> str:
        return f"{self.name} {self.qualifier}".strip()


@dataclass
class _Clause:
    kind: str = "main"  # "main", "after" (happens before its host) or "before" (happens after its host)
    after_comma: bool = False
    ends_with_comma: bool = False
    started: bool = False
    # "first" (before the previous step), "way" (before the previous step's goal), "all" (before every step) or
    # "sentence" (before its sentence's first step)
    rel: str | None = None
    pin: bool = False  # its landmarks are where the robot stops
    task: bool = False  # pinned by 'your task', 'your job': unpinned if its sentence goes on to other steps
    reverse: bool = False
    opener: str | None = None  # "sub" ('after', 'before', ...), "lead" ('passing'), "via" ('via'), "purpose" ('to reach')
    verb_mark: int = 0  # how many landmarks the clause had at its last verb
    verbs: int = 0  # how many verbs it has read
    avoided: list[_Mention] = field(default_factory=list)  # what its negation names
    positioned: bool = False  # a position word followed its phrase ('the fountain last')
    marker: str = ""  # the subordinator that led it ('after', 'having', 'before')
    via_first: bool = False  # 'via' came before any of its landmarks ('..., go via the kiosk')
    sentence: bool = False  # opens a sentence (not a step of a sequence: 'then', 'after that')
    negated: bool = False  # holds a negation
    refers: bool = False  # says 'there' or 'it' ('before you get there': before the clause it hangs on)
    phrases: list[tuple[int, _Mention]] = field(default_factory=list)

    def ordered(self) -> list[_Mention]:
        return [m for _, m in sorted(self.phrases, key=lambda rm: rm[0])]


@dataclass
class _State:
    role: int | None = None
    weak: int | None = None
    verb_role: int | None = None
    det: bool = False
    introduced: bool = False  # the phrase follows an article, preposition or verb (so it is meant as an object)
    neg: str | None = None  # None, "long" (to the clause's end) or "short" (to the next comma)
    offneg: bool = False
    expect_verb: bool = False  # after a relative 'that'/'which'
    keep_away: bool = False  # the negation keeps away from something ('avoid', 'stay clear of'), not a way through
    copula: bool = False  # right after 'is', 'are': a bare word here describes ('is slippery')
    relative: bool = False  # inside a relative clause about a landmark ('the kiosk that sells papers')
    soft_neg: bool = False  # the negation forbids stopping only ('don't stop at')
    alternative: bool = False  # after 'or': the next phrase is an alternative to the one before
    existential: bool = False  # in a 'there is' clause: what it names is introduced, not visited
    thing: bool = False  # after a verb taking a thing ('grab', 'deliver'): its direct object is no place
    listing: bool = False  # after a colon: its bare words are items ('do the rounds: barn, silo, mill')
    becoming: bool = False  # after 'getting', 'becoming': a bare adjective says how things are ("it's getting dark")
    heading: bool = False  # after 'towards': the next landmark gives a heading
    activity: bool = False  # after an activity verb ('fill', 'lock'): its object placed by a relation is a thing

    def reset(self) -> None:
        self.role = self.weak = self.verb_role = None
        self.neg = None
        self.offneg = self.expect_verb = self.copula = self.keep_away = self.relative = self.soft_neg = False
        self.alternative = self.existential = self.thing = self.listing = self.becoming = self.heading = False
        self.activity = False


class RuleBasedExtractor(LandmarkExtractor):
    """Offline parser of the instruction's structure (see the module docstring): ordered landmarks with their
    qualifiers, the landmarks to avoid and the surfaces to keep to."""

    def __init__(self) -> None:
        names, self._adjectives = catalogue_lexicon()
        names = names | PARK_NOUNS
        self._names = names
        self._multiword_nouns = {tuple(n.split()) for n in names if " " in n}
        # with the '-es' plurals ('benches', 'boxes'); '-s' plurals are read by stripping the 's'
        self._nouns = {n.split()[-1] for n in names} | {n.split()[-1] + "es" for n in names
                                                        if n.endswith(("ch", "sh", "x", "s"))}
        self._lexicon_words = {w for n in names for w in n.split()} | self._nouns
        self._cue_keys = {tuple(k.split()): v for k, v in CUES.items()}
        self._verb_keys = {tuple(k.split()) for k in VERB_ROLES if " " in k}
        self._max_len = max(len(k) for k in [*self._cue_keys, *self._multiword_nouns, *self._verb_keys])
        known = ({w for k in CUES for w in k.split()} | {w for k in VERB_ROLES for w in k.split()} | DIRECTIONS
                 | FILLER | ARTICLES | GENERIC | SURFACES | GOAL_WORDS | ORDINALS | SIZE_WORDS | COLOUR_WORDS)
        self._speller = Speller(known)

    # -- tokens --------------------------------------------------------------------------------------------------

    def _tokens(self, instruction: str) -> list[tuple[str, str, int | None]]:
        """(text, kind, role) tokens: kinds are the cue kinds, 'noun' (a catalogue name), 'verb', 'drop', 'det',
        'word'."""
        text = clean_text(instruction)
        text = SIDE.sub(self._side_or_relation, text)
        text = CLOCK_TIME.sub(" ", DISTANCE.sub(" ", SPEED.sub(" ", text)))
        words = self._speller.correct(TOKEN.findall(text))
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
                    out.append((" ".join(key), "verb", VERB_ROLES[" ".join(key)]))
                    break
                if n == 1:
                    out.append((key[0], self._word_kind(key[0]), VERB_ROLES.get(key[0])))
            i += n
        for k in range(1, len(out) - 1):
            if out[k][0] in _STATE_WORDS and out[k - 1][1] == "det" and (described := next(
                    (j for j in range(k + 1, len(out)) if out[j][0] not in COLOUR_WORDS | SIZE_WORDS), k)) < len(out) \
                    and out[described][1] == "noun":
                out[k] = (out[k][0], "word", None)  # 'the busy (yellow) kiosk': part of its name
            elif out[k][1] == "word" and out[k - 1][0] in PERSONS and (out[k][0].endswith(("s", "ed"))
                                                                      or out[k][0] in _GROUP_VERBS) \
                    and out[k][0] not in self._lexicon_words:
                out[k] = (out[k][0], "verb", None)  # 'my mum uses a walker': what a person does
            elif out[k][0] in _STORY_VERBS and out[k][1] == "word" and out[k - 1][1] in ("noun", "word"):
                out[k] = (out[k][0], "verb", None)  # 'the signpost blew down': no name goes on past its verb
            elif out[k][1] == "drop" and out[k][0].endswith("ly") and out[k + 1][0].endswith("ed") \
                    and out[k - 1][1] in ("det", "word"):
                out[k] = (out[k][0], "word", None)  # 'the newly painted gate': part of its name
            elif out[k][1] == "noun" and " " not in out[k][0] and out[k + 1][0] in ("them", "it", "those") \
                    and out[k - 1][1] in ("and", "comma", "hard") \
                    and not (k + 2 < len(out) and out[k + 2][0] in ("is", "was", "will")):  # ('fountain it is')
                out[k] = (out[k][0], "verb", None)  # '... and bin them at the bus stop': a noun used as a verb
            elif out[k][0] in _WAY_POINTS and out[k][1] == "drop" and k > 2 and out[k - 1][0] == "the" \
                    and out[k - 2][0] in ("at", "by", "near") and out[k - 3][1] == "noun":
                out[k] = (out[k][0], "word", None)  # 'the signpost at the fork': where on the way it stands
            elif out[k][1] == "verb" and out[k - 1][1] == "det" and " " not in out[k][0] and (
                    out[k + 1][0] in ("is", "are") or (k + 2 < len(out) and out[k + 1][1] in ("verb", "word")
                                                       and " " not in out[k + 1][0]
                                                       and out[k + 2][0] in ("is", "are"))):
                out[k] = (out[k][0], "word", None)  # round 23: 'my walking stick is by X': a subject, no verbs
                if out[k + 1][1] == "verb" and out[k + 1][0] not in ("is", "are"):
                    out[k + 1] = (out[k + 1][0], "word", None)
            elif out[k][1] == "verb" and k > 1 and out[k - 1][0] in _POSSESSIVES and out[k - 2][0] in _LEFT_VERBS \
                    and " " not in out[k][0]:
                out[k] = (out[k][0], "word", None)  # round 27: 'left his walking stick by X': the thing left
                if out[k + 1][1] == "verb" and " " not in out[k + 1][0]:
                    out[k + 1] = (out[k + 1][0], "word", None)
            elif out[k][0] in _COMPASS and out[k - 1][0] == "the" and out[k + 1][1] == "noun":
                out[k] = (out[k][0], "word", None)  # round 23: 'the west gate': which gate, part of its name
            elif out[k][0] == "end" and out[k][1] == "verb" and (out[k - 1][0] in _OWNERS or (
                    out[k - 1][0] in _COMPASS and out[k - 2][0] in ("the", *_OWNERS))):
                out[k] = ("end", "drop", None)  # round 24: 'at the north end', 'at our end': a part, no 'end at'
            elif out[k][0] == "sorry" and out[k - 1][1] == "noun" and out[k + 1][1] == "det":
                out[k] = ("sorry", "correct", None)  # 'go to the solar panel sorry the solar array': a correction
            elif out[k][0] in ("halfway", "midway") and out[k + 1][0] == "between" \
                    and out[k - 1][1] in ("noun", "word"):
                out[k] = (out[k][0], "word", None)  # 'the bench halfway between X and Y': its relation
            elif out[k][0] == "following" and out[k + 1][1] == "det" and k + 2 < len(out) \
                    and out[k + 2][1] in ("noun", "word") and (out[k - 1][1] == "noun" or out[k - 1][0].endswith("ed")):
                out[k] = ("after", "after", None)  # 'visited following the slide': after it (not 'keep following')
        for k in range(len(out) - 2, -1, -1):
            word, nxt = out[k][0], out[k + 1]
            if word.endswith("'s") and len(word) > 3 and nxt[1] == "word" and nxt[0].endswith("ing") \
                    and word[:-2] not in self._lexicon_words:
                out[k:k + 1] = [(word[:-2], self._word_kind(word[:-2]), None), ("is", "verb", None)]  # 'he's fixing'
        for k in range(3, len(out)):
            if not ((out[k][0] == "for" and out[k - 2][1] == "det" and (
                    (out[k - 1][1] == "word" and out[k - 3][0] in GIVE_VERBS | THING_VERBS | {"carry", "take"})
                    or (out[k - 1][1] == "noun" and out[k - 3][0] in _CHECK_VERBS)))
                    or (out[k][0] == "with" and out[k - 1][0] in ("there", "here")
                        and out[k - 2][0] in _OBJECT_PRONOUNS)):
                continue
            j = k + 1 + (k + 1 < len(out) and out[k + 1][1] == "det")
            while j < len(out) and out[j][1] == "word" and out[j][0] not in self._lexicon_words:
                j += 1
            if j > k + 1 and out[j - 1][1] == "word" and (j == len(out) or out[j][1] in ("comma", "hard", "prep")):
                # 'take the leaflets for the summer fair to ...', 'check the bench for leaves', 'meet me there with
                # the shopping': what a thing is for, what to look for, what to bring; no place
                out[k:j] = [(t[0], "drop", None) for t in out[k:j]]
        end = len(out) - 1 - (bool(out) and out[-1][0] in ".!")
        while end > 2 and (out[end][1] == "drop" or out[end][0] == "please") \
                and out[end][0] not in ("backwards", "backward"):
            end -= 1  # 'fountain, statue, kiosk, backwards please.'
        if end > 1 and out[end][0] in ("backwards", "backward") and out[end - 1][1] == "comma":
            out[end] = (out[end][0], "reverse", None)  # 'phone box, kiosk, statue, backwards.'
        for k in range(1, len(out)):
            if out[k][0] in ("route", "loop", "circuit", "sequence") and out[k - 1][0] == "the" \
                    and k + 1 < len(out) and out[k + 1][1] == "noun" and out[k][1] == "word":
                out[k] = (out[k][0], "drop", None)  # 'drive the route red post, cistern, ...': the route is the list
            if out[k][0] in ("backwards", "backward") and out[k - 1][0] in (".", "!", ";") \
                    and (k + 1 == len(out) or out[k + 1][1] in ("comma", "hard")):
                out[k] = (out[k][0], "reverse", None)  # '... gate, signpost, kiosk. Backwards today, please.'
        return out

    def _side_or_relation(self, match: re.Match) -> str:
        """A turn or side phrase is dropped, but 'at the end of the path' right after a landmark says where it is."""
        before = match.string[:match.start()].split()
        if match.group() in RELATION_CUES and before and (before[-1].rstrip("s") in self._nouns
                                                           or before[-1] in ("one", "ones")):
            return match.group()
        return " "

    def _word_kind(self, word: str) -> str:
        if word in ARTICLES:
            return "det"
        if word in VERB_ROLES:
            return "verb"
        if word in self._nouns or word.rstrip("s") in self._nouns:
            return "noun"
        if word in DIRECTIONS or all(part in DIRECTIONS for part in word.split("-")):
            return "drop"
        if word in FILLER or (word.endswith("ly") and len(word) > 4 and word not in self._adjectives):
            return "drop"
        return "word"

    # -- phrases -------------------------------------------------------------------------------------------------

    def _split(self, words: list[str]) -> tuple[list[str], list[str]]:
        """A phrase's words before its first relation (the object) and from it (the qualifier), keeping a
        catalogue name whole ('bale of hay', 'figure on a pedestal')."""
        for i in range(1, len(words)):
            for n in (7, 6, 5, 4, 3, 2, 1):  # the longest relation first: 'to the left of', 'in front of'
                if i + n > len(words):
                    continue
                rel = " ".join(words[i:i + n])
                if (rel in _RELATIONS and rel != "of") or rel in _COUNTED_FROM:
                    if any(" ".join(words[j:k]) in self._names for j in range(i) for k in range(i + 1, len(words) + 1)):
                        continue
                    return words[:i], words[i:]
        return words, []

    def _head(self, name_words: list[str]) -> list[str]:
        """The object's noun without its adjectives and ordinals ('water tank' of 'white water tank')."""
        k = 0
        while k < len(name_words) - 1 and (name_words[k] in self._adjectives | _COMPARED or name_words[k] in ORDINALS
                                           or name_words[k].isdigit() or name_words[k] in _NUMBER_WORDS):
            k += 1
        return name_words[k:]

    # -- parsing -------------------------------------------------------------------------------------------------

    def parse(self, instruction: str) -> InstructionParse:
        segments, avoid, stay_on, scene = self._clauses(instruction)
        # 'There's a bench by the hedge - stop there.': a scene no later clause refers to is where to go
        route = self._anchors_restated(self._context_dropped(self._assemble(segments), segments), segments) \
            or list({m.phrase: m for m in scene}.values())
        if len(route) > 1 and all(m.position is not None for m in route) \
                and len({m.position for m in route}) == len(route):
            route.sort(key=lambda m: m.position)  # 'the fountain is stop two; the kiosk is stop one'
        # 'Don't stop at the kiosk; go past it': a landmark not to stop at that the route goes by is visited.
        visited = {m.phrase for m in route}
        avoid = [m for m in avoid if not (m.soft_avoid and m.phrase in visited)]
        excluded = {m.phrase for m in avoid}  # 'visit A, B and C, except B': what is avoided is not visited
        order = [self._as_presented(m, scene) for m in route if m.phrase not in excluded]
        seen: set[str] = set()
        avoided = []
        for m in avoid:
            if m.phrase not in seen:
                seen.add(m.phrase)
                avoided.append(Landmark(m.name, m.qualifier))
        return InstructionParse(tuple(Landmark(m.name, m.qualifier) for m in order), tuple(avoided),
                                self._surfaces(stay_on))

    @staticmethod
    def _anchors_restated(route: list[_Mention], segments: list[list[_Clause]]) -> list[_Mention]:
        """'..., before that the yellow slide, and before the slide the red road post': a landmark named again only
        as what a 'before' / 'after' clause hangs on is the earlier one, which takes the anchor's place in the
        order (the anchor's step is where the relation put it)."""
        anchors = {id(c.phrases[0][1]) for segment in segments for c in segment
                   if c.kind in ("after", "before") and c.marker and len(c.phrases) == 1
                   and " back " not in f" {c.marker} "}  # ('on the way back to the gate': a return to it)
        out = list(route)
        for m in route:
            if id(m) not in anchors or m.qualifier:
                continue
            words, at = set(m.name.split()), out.index(m)
            earlier = next((k for k, e in enumerate(out[:at]) if words < set(e.name.split())
                            and m.head.split()[-1] in e.name.split()), None)
            if earlier is not None:
                out[at] = out[earlier]
                del out[earlier]
        return out

    def _context_dropped(self, route: list[_Mention], segments: list[list[_Clause]]) -> list[_Mention]:
        """An instruction naming the park's objects, told inside a longer message: a sentence that names none of
        them and does not ask to go anywhere is context ('The rain has stopped.', 'We're setting up the charity fun
        run tomorrow.', 'Any questions, ask Tom.'): what it names is no place of the route. One that asks ('Then the
        windmill.', 'The scarecrow is the goal.') keeps what it names."""
        if not any(self._names_object(m.name.split()) for m in route):
            return route
        pinned = {id(m) for segment in segments for c in segment if c.pin for _, m in c.phrases}
        live = {m.sentence for m in route if self._known(m) or m.bidden or id(m) in pinned}
        # In a sentence that names them, a phrase naming no park object is a place of the route only if the way's
        # words place it there ('to the boathouse', 'then the lamppost', 'on the way', 'last'), or where it is
        # does ('the keys by the bench'); else it is what the request is about ('count the coins', 'for the
        # history bit', 'wait for the number 12').
        placed = pinned | {id(m) for segment in segments for c in segment if c.rel or c.marker for _, m in c.phrases}
        opening = {id(next(m for m in route if m.sentence == k)) for k in {m.sentence for m in route}}
        return [m for m in route if m.sentence in live and (
            self._known(m) or m.cued or (m.bidden and id(m) in opening) or id(m) in placed
            or self._names_object(m.qualifier.split())
            or bool(set(m.qualifier.split()) & self._lexicon_words))]

    def _known(self, mention: _Mention) -> bool:
        """Whether a landmark's name has a word of the park's lexicon (the catalogue's or everyday park objects)."""
        words = mention.name.split()
        return self._names_object(words) or bool(set(words) & self._lexicon_words)

    @staticmethod
    def _subject_clause(tokens: list[tuple[str, str, int | None]], i: int) -> bool:
        """Whether a clause with its own subject opens at token i ('..., your goal is the hut', '... - the shelter
        is where you wait', '..., the last stop is the hut'): a noun phrase, then 'is' or 'are'."""
        j, counted = i, ORDINALS | {"final"}
        while j < len(tokens) and (tokens[j][1] in ("det", "word", "noun") or tokens[j][0] in counted or (
                tokens[j][0] in _POSITION_NOUNS and j > i and tokens[j - 1][0] in counted)):
            j += 1
        return i < j < len(tokens) and (tokens[j - 1][1] in ("word", "noun") or tokens[j - 1][0] in _POSITION_NOUNS) \
            and (tokens[j][0] in ("is", "are") or (tokens[j][1] == "pin" and tokens[j][0].startswith(("is ", "are "))))

    @staticmethod
    def _bids(tokens: list[tuple[str, str, int | None]], i: int) -> bool:
        """Whether the sentence opening at token i asks to go somewhere: its first word (courtesies and fillers
        aside) is a verb of going or visiting, a sequence word, a preposition of the way or an order marker, or it
        places what it names on the route ('on the way', 'in that order', 'is the goal')."""
        j = i
        while j < len(tokens) and (tokens[j][1] in ("drop", "comma") or tokens[j][0] in _COURTESIES):
            j += 1
        if j < len(tokens):
            text, kind, role = tokens[j]
            if (kind == "verb" and (role is not None or text in _GOING)) or kind in _BIDDING_CUES or (
                    kind in ("hard", "prep") and text not in ".;!?"):
                return True  # 'Then the windmill.', 'To the kiosk next.'
        for text, kind, _ in tokens[i:]:
            if text in ".;!?":
                return False
            if kind in _PLACING_CUES:
                return True
        return False

    @staticmethod
    def _as_presented(mention: _Mention, scene: list[_Mention]) -> _Mention:
        """'There's a bench behind the statue. Go to that bench.': a bare mention of a landmark a 'there is' clause
        presented is that landmark, with its description."""
        if mention.qualifier:
            return mention
        words = set(mention.name.split())
        head = mention.head.split()[-1]  # ('that sign' for 'a blue direction sign')
        return next((m for m in scene if m.presented and m.head.split()[-1] == head and words <= set(m.name.split())
                     and (m.qualifier or m.name != mention.name)), mention)

    @staticmethod
    def _surfaces(stay_on: list[str]) -> tuple[str, ...]:
        """Each surface once: 'the trail' after 'the dirt trail' is the same one."""
        out: list[str] = []
        for surface in stay_on:
            if not any(s == surface or s.endswith(" " + surface) for s in out):
                out.append(surface)
        return tuple(out)

    def _clauses(self, instruction: str) -> tuple[list[list[_Clause]], list[_Mention], list[str], list[_Mention]]:
        """The steps' clauses, the landmarks to avoid, the surfaces, and the landmarks a 'there is' sentence only
        introduces (the scene)."""
        tokens = self._tokens(instruction)
        segments: list[list[_Clause]] = [[_Clause()]]
        avoid: list[_Mention] = []
        scene: list[_Mention] = []
        scene_sentence: dict[int, int] = {}  # the sentence each scene landmark was named in
        sentences = {"read": 0, "bidden": self._bids(tokens, 0), "start": 0}
        listed: list[_Mention] = []  # every landmark read, for 'the former' and 'the latter'
        stay_on: list[str] = []
        np: list[str] = []
        st = _State()
        # ('heading': the last landmark read after 'towards', which a 'but stop at X' leaves a heading only)
        memory: dict[str, _Mention | None] = {"last": None, "positive": None, "heading": None, "added": None}
        closed_at = {"positive": -1}  # the token that ended the last landmark's phrase
        added_at = {"i": -1}  # the token that ended the last landmark's phrase added to the route
        # After a correction, the landmarks before the one it replaced that its further landmarks replace too
        # ('visit the fountain and the kiosk. Actually, make that the statue and the kiosk').
        correcting: dict[str, list[_Mention] | int] = {"earlier": [], "added": 0}
        plan_b = {"on": False}  # in a sentence giving a fallback ('if it is busy, go to the fountain instead')
        # where the people a story sentence is about are ('the kids are at the slide ... meet them there')
        # 'left': the story tells where something was left ('I dropped my gloves by the bin'), kept whole to fetch
        # 'placed': the sentence opens by telling where a thing is ('My coat is in the blue car.')
        story: dict[str, bool | _Mention | None] = {"on": False, "people_at": None, "left": False, "mid": False,
                                                    "placed": False}
        # the first thing a story left somewhere ('I left my thermos at the hut - silver, with a dent'): a later
        # 'fetch it' / 'get them' fetches it, whatever the story said after it
        left_thing: dict[str, _Mention | None] = {"thing": None}

        def clause() -> _Clause:
            return segments[-1][-1]

        def close_np(before_word: bool = False) -> None:
            """End the phrase being read; `before_word`: an article or verb follows, so an adjective alone is not
            'the blue [one]' ('a short drive', 'your second the fountain')."""
            if not np:  # nothing read: a filler word ('past both benches') keeps the phrase introduced
                st.det = False
                return
            words = list(np)
            np.clear()
            if st.relative:  # what a relative clause mentions describes its landmark: 'the signpost that points to X'
                st.det = st.introduced = False
                return
            # a count introduces a phrase as an article does ('there are two vans')
            introduced = st.introduced or st.det or st.listing
            had_article = st.det or any(w in ARTICLES or w in _NUMBER_WORDS or w.isdigit() for w in words)
            st.det = st.introduced = False
            while words and (words[-1] in _DANGLING or words[-1] in ARTICLES or words[-1] == "and"):
                words.pop()
            if words and words[-1].endswith("'s") and len(words[-1]) > 2:  # 'the slide's left side'
                words[-1] = words[-1][:-2]
            phrase = normalise_phrase(" ".join(words))
            if not phrase:
                return
            words = phrase.split()
            while len(words) > 1 and (words[0] in _COUNTS or words[0].isdigit()):
                words = words[1:]  # 'both benches', 'all the bales': not part of the name
            name, qualifier = self._split(words)
            while len(name) >= 2 and name[-1] in self._adjectives and self._names_object(name[-2:-1]):
                name = [name[-1], *name[:-1]]  # 'the statue (bronze)', 'the car red': the bronze statue
            head = self._head(name)
            if set(words) & GOAL_WORDS or " ".join(name) in ("final stop", "last stop", "end point"):
                if not set(words) & self._lexicon_words - {"stop"}:
                    clause().pin = True
                    clause().task = bool(set(words) & TASK_WORDS)
                    return
            if words[0] in GOAL_WORDS | _ROUTE_POINTS and len(name) > 1 and self._names_object(name[1:]):
                if clause().phrases:  # 'destination kiosk, waypoint statue': each labelled item on its own
                    segments[-1].append(_Clause(started=True))
                clause().pin = clause().pin or words[0] in GOAL_WORDS  # 'target solar panel': the goal, named
                st.role = START if words[0] == "origin" else st.role
                words = words[1:]  # 'checkpoint kiosk': the kiosk
                name, qualifier = self._split(words)
                head = self._head(name)
            part = name.index("of") if "of" in name[1:-1] else 0
            if part and all(w in GENERIC or w in ARTICLES for w in name[part + 1:]) and not qualifier \
                    and not any(w in GENERIC or w in self._lexicon_words or w in PARK_NOUNS for w in name[:part]):
                return  # round 19: 'the Friends of the Park', 'a calendar of the park': of the whole park, no place
            if part and all(w in GENERIC or w in ORDINALS or w in PARTS or _is_thing(w) for w in name[:part]) \
                    and any(w not in GENERIC and w not in ARTICLES for w in name[part + 1:]):
                name, qualifier = self._split([w for w in name[part + 1:] if w not in ARTICLES] + qualifier)
                head = self._head(name)  # 'a lap of the fountain', 'a photo of the statue': the fountain, the statue
            core = next((name[:k] for k, w in enumerate(name) if w in _SURFACE_RELATIONS and k), head)
            content = [w for w in core if w not in GENERIC or w in SURFACES]
            if content and content[-1] in SURFACES and content[-1] not in self._nouns:
                joined = [w for w in qualifier[1:] if w not in ARTICLES] if qualifier[:1] in (["at"], ["from"]) else []
                said_of = i < len(tokens) and (tokens[i][0] in _COPULAS | {"has", "have"} or tokens[i][1] == "negafter")
                state = said_of and st.role is None and st.verb_role is None and st.weak is None
                if not (st.neg or st.offneg or state):  # ('the lawn is wet': no way to keep to)
                    stay_on.append(" ".join(name) if joined else phrase)
                if not (set(joined) & self._lexicon_words):
                    related = self._related_object(qualifier) if st.existential and qualifier else None
                    if related is not None and self._names_object(related[0]):
                        # round 24: "there's a branch across the trail by the cabin, so don't go that way": the
                        # cabin is what 'there' or 'that way' then points at
                        memory["last"] = _Mention(" ".join(related[0]), " ".join(related[1]),
                                                  " ".join(self._head(related[0])))
                    return
                name, qualifier = self._split(joined)  # 'join the trail at the fence': the fence is where it starts
                head = self._head(name)
            way = [w for w in qualifier[1:] if w not in ARTICLES]
            if qualifier[:1] in (["on"], ["along"]) and way and way[-1] in _LINEAR_WAYS:
                if not (st.neg or st.offneg):  # 'to the kiosk on the pavement': the way there, no qualifier
                    stay_on.append(" ".join(way))
                qualifier = []
            resolved = head[-1] in ("one", "ones") or (not before_word and not st.becoming and all(
                w in ORDINALS or w in self._adjectives for w in name))
            if not resolved and all(w in ORDINALS or w in self._adjectives for w in name) and not qualifier:
                return
            # 'the balloons at the slide', 'grab it from the shelf in the hut' (not 'go to the gap in the fence', nor
            # what a story left there): a thing there, the place the qualifier's
            placed_thing = (st.role is None or st.thing) and not (story["on"] and story["left"]) \
                and self._placed_thing(name, qualifier)
            antecedent = memory["last"]
            if resolved:
                if antecedent is None:
                    return
                modifiers = [w for w in name if w not in ("one", "ones")]
                if not modifiers and not qualifier:
                    return
                if modifiers in (["last"], ["final"]) and not qualifier and len(listed) > 1 \
                        and antecedent is listed[-1] and not _plural(antecedent.name, self._lexicon_words) \
                        and any(m is antecedent for c in segments[-1] for _, m in c.phrases):
                    return  # 'white gate, green gate, black gate, and stop at the last one': the black gate
                head = antecedent.head.split()
                plural = head[-1][:-1] in self._lexicon_words or not head[-1].endswith(("ss", "us", "is"))
                if name[-1] != "ones" and head[-1].endswith("s") and plural:
                    # 'the hay bales ... the one closest to the cabin', 'the three tanks: green, white, grey'
                    head = [*head[:-1], head[-1][:-1]]
                    if antecedent.name.split()[-1] == antecedent.head.split()[-1] and any(
                            m is antecedent for _, m in clause().phrases):
                        unsay(antecedent)  # 'the two cabins, the red one first': its members are the stops
                name = modifiers + head
            elif (all(w in GENERIC or w[:-1] in GENERIC or w in ARTICLES or w.isdigit() or w == "of" for w in name)
                  or self._not_a_place(name, (st.thing or (st.activity and bool(qualifier)))
                                       and st.role is None and st.weak is None)
                  or (st.role is None and st.weak is None and self._carried(name))
                  or placed_thing) \
                    and not (story["on"] and story["left"] and qualifier and _is_thing(name[-1])):
                if not qualifier:
                    return
                # 'the area near the kiosk', 'its trip at the shelter', 'the man at the kiosk': the object is the
                # qualifier's
                related = self._related_object(qualifier)
                if related is None:
                    return
                name, qualifier = related
                head = self._head(name)
            if not self._names_object(name) and not (set(name) & self._lexicon_words) and (
                    not introduced or (not had_article and (
                    st.copula or (len(name) == 1 and (name[0].endswith("ing") or st.neg or (
                        st.role is None and st.weak is None and not qualifier and not st.listing)))))):
                # a bare word opening a clause is not an object ('hello'), nor a lone gerund, 'is slippery', a
                # word a negation governs without an article ("don't rush", 'not too fast'), or one a verb takes
                # without article or preposition ('we got lost', 'go say hi')
                return

            if st.copula and not had_article and not self._names_object(name):
                return  # 'where the car is parked', 'the kiosks are red'
            if st.alternative and not st.neg:
                st.alternative = False  # 'the bench or the picnic table': the first one named is taken
                return
            reference = name in (["latter"], ["former"]) and len(listed) >= (1 if name == ["latter"] else 2)
            if reference:
                named = listed[-1 if name == ["latter"] else -2]  # 'a kiosk and a fountain; the latter first'
                if named.sentence < sentences["read"]:
                    unsay(named)  # 'The gate and the slide are on your list. Visit the latter': presented there
                name, qualifier, head = named.name.split(), named.qualifier.split(), named.head.split()
            if qualifier and self._related_object(qualifier) is None:
                qualifier = []  # 'the gate on a bearing of 040', 'the guidepost with the kids': relates to no place
            mention = _Mention(" ".join(name), " ".join(qualifier), " ".join(head))
            memory["last"] = mention
            if not reference:
                listed.append(mention)
            if plan_b["on"]:
                return
            if st.existential or story["on"]:
                if story["on"]:  # what was left there is fetched whole ('... my gloves by the bin. Fetch them')
                    left = story["left"] and (_is_thing(name[-1]) or (
                        bool(qualifier) and not self._names_object(name)))  # ('my teddy at the slide')
                    story["people_at"] = mention if left else self._place_of(mention) or mention
                    if left and left_thing["thing"] is None and (story["placed"] or any(
                            t[0] in _LEFT_VERBS for t in tokens[sentences["start"]:i])):  # (not 'we had lunch by X')
                        left_thing["thing"] = mention
                mention.presented = not story["on"]
                scene.append(mention)  # 'there's a kiosk and a fountain': named, not yet visited
                scene_sentence[id(mention)] = sentences["read"]
                return
            if (st.neg or st.offneg) and avoided_at["i"] and not self._names_object(name) \
                    and not set(name) & self._lexicon_words and any(
                        t[1] == "comma" for t in tokens[avoided_at["i"]:i]) and not any(
                        t[0] in (".", "!", "?", ";") for t in tokens[avoided_at["i"]:i]):
                return  # 'avoid the hut, a swarm of bees has moved in': a remark after the avoided place
            if st.neg or st.offneg:  # 'keep off the slide': a landmark, kept away from
                avoided_at["i"] = i
                mention.soft_avoid = st.soft_neg
                avoid.append(mention)
                clause().avoided.append(mention)
                return
            previous = memory["positive"]
            # 'the statue, the bronze one' refines it (also in the next sentence: '... Not the large one, the small
            # one.'); 'the bench under the tree, then the one by the fence' is another
            same_step = segments[-1][0].sentence or any(previous is m for c in segments[-1] for _, m in c.phrases)
            if resolved and previous is not None and previous.head == mention.head and self._refines(previous, name) \
                    and same_step and not (previous.qualifier and mention.qualifier):
                if mention.name != mention.head:  # 'the large panel, the one closest to the gate' stays large
                    previous.name = mention.name  # 'the statue, the bronze one'; 'the bale, the one by the fence'
                previous.qualifier = previous.qualifier or mention.qualifier
                return
            # 'the booth, the phone booth', 'the bench, the bench by the hedge': the same landmark said more exactly
            appositive = closed_at["positive"] >= 0 and tokens[closed_at["positive"]][1] == "comma" and all(
                tokens[k][1] in ("det", "noun", "word", "rel", "weak") or tokens[k][0] in _AFFIRMATIONS
                or (tokens[k][1] == "comma" and tokens[k + 1][0] in _AFFIRMATIONS)  # ('the big one, yeah the ...')
                for k in range(closed_at["positive"] + 1, i))
            # 'then the kiosk. The red kiosk.', 'the gate... white gate.': a sentence that only names the landmark
            # just named, with more words, says it again more exactly
            fragment = closed_at["positive"] >= 0 and tokens[closed_at["positive"]][0] == "." and all(
                tokens[k][1] in ("det", "noun", "word", "rel", "weak") or tokens[k][0] == "."
                or tokens[k][0] in _AFFIRMATIONS
                for k in range(closed_at["positive"] + 1, i)) and (
                i >= len(tokens) or tokens[i][0] in (".", "!", "?") or tokens[i][0] in _AFFIRMATIONS)
            if fragment and previous is not None and mention.name == previous.name \
                    and mention.qualifier == previous.qualifier:
                fragment = False  # 'Tank. Tank.': named twice
            appositive = appositive or fragment
            said_again = previous is not None and mention.name == previous.name  # '..., statue first': an order
            if said_again and (nxt := next_significant(i - 1)) is not None and nxt[0] in _POSITIONS:
                appositive = False
            if appositive and previous is not None and not resolved and same_step and self._restates(previous, mention):
                previous.name, previous.head = mention.name, mention.head
                previous.qualifier = mention.qualifier or previous.qualifier
                return
            memory["positive"] = mention
            closed_at["positive"] = i
            add_landmark(mention)

        avoided_at = {"i": 0}  # where the last avoided landmark was read

        def add_landmark(mention: _Mention) -> None:
            role = st.role
            if role is None:
                role = st.verb_role if st.verb_role is not None else st.weak
            mention.sentence, mention.bidden = sentences["read"], sentences["bidden"]
            opened = i - 1
            while opened > 0 and tokens[opened - 1][1] in ("det", "word", "noun"):
                opened -= 1
            said = [t[0] for t in tokens[max(opened - 3, 0):opened]] + [t[0] for t in tokens[i:i + 2]]
            mention.again = bool(set(said) & _RETURN_WORDS)
            # a way's word placed it ('to', 'past', 'visit'), or it goes on a list of places ('the kiosk, then the
            # slide')
            before, listed_after = memory["added"], all(
                tokens[k][1] not in ("verb", "prep", "weak") or tokens[k][0] in mention.name.split()
                for k in range(added_at["i"] + 1, min(i, len(tokens))))
            mention.cued = role is not None or bool(clause().marker) or (
                before is not None and before.sentence == mention.sentence and listed_after
                and (before.cued or self._known(before)))
            memory["added"], added_at["i"] = mention, i
            mention.role = GOAL if role is None else role
            if st.heading:
                memory["heading"] = mention
            if pending_position["n"] is not None:
                mention.position, pending_position["n"] = pending_position["n"], None
            clause().phrases.append((mention.role, mention))
            correcting["added"] += 1
            if correcting["added"] > 1 and correcting["earlier"]:
                unsay(correcting["earlier"].pop(0))

        def unsay(wrong: _Mention | None) -> None:
            for c in (c for segment in segments for c in segment):
                c.phrases = [(r, m) for r, m in c.phrases if m is not wrong]

        def new_clause(kind: str = "main", after_comma: bool = False) -> None:
            close_np()
            st.reset()
            c = clause()
            if c.kind == "main" and not c.phrases and (c.rel or c.pin or not c.started):
                c.kind = kind  # 'Before that, go by the post': the marker belongs to the clause it leads
                c.after_comma = c.after_comma or after_comma
                return
            segments[-1].append(_Clause(kind=kind, after_comma=after_comma))

        def next_significant(i: int) -> tuple[str, str, int | None] | None:
            for tok in tokens[i + 1:]:
                if tok[1] not in ("comma", "and", "drop"):
                    return tok
            return None

        def starts_clause(tok: tuple[str, str, int | None] | None) -> bool:
            return tok is not None and (tok[1] in _CLAUSE_STARTERS or (tok[1] == "prep" and tok[2] == START))

        def describe(landmark: _Mention, j: int) -> int:
            """Add the relation starting at token j ('next to the fountain') to the landmark's qualifier; returns
            the index of its last token."""
            k = j + 1
            while k < len(tokens) and (tokens[k][1] in ("det", "noun", "word", "rel") or tokens[k][0] in _RELATIONS):
                k += 1
            words = [t[0] for t in tokens[j:k]]
            landmark.qualifier = normalise_phrase(" ".join([landmark.qualifier, *words]).strip())
            return k - 1

        def unsay_negation() -> bool:
            """Whether the clause read is a negation only of order ('don't go past X before / until ...'): then its
            landmarks are visited, not avoided."""
            close_np()
            host = clause()
            negated_way = st.neg == "long" or (st.neg == "short" and host.verbs > 0)  # "don't go to X before Y"
            if not (host.negated and host.avoided and negated_way and not st.keep_away and not host.phrases):
                return False
            for m in host.avoided:
                avoid[:] = [a for a in avoid if a is not m]
                m.role = PATH
                host.phrases.append((PATH, m))
            host.avoided.clear()
            host.negated = False
            return True

        def pair_ahead(i: int) -> bool:
            """Whether a phrase and then 'after'/'before' follow: 'X after Y, Z after X' pairs its clauses."""
            words = 0
            for tok in tokens[i + 1:]:
                if tok[1] in ("det", "noun", "word"):
                    words += 1
                elif tok[0] in ("comes", "come", "is", "goes") and words:
                    continue  # 'and the fountain comes after the statue'
                elif tok[1] in ("after", "before") and tok[0] in ("after", "before"):
                    return words > 0
                elif tok[1] == "prep" and not words:
                    continue  # ', and to the gate after the kiosk'
                elif tok[1] not in ("comma", "and"):
                    return False
            return False

        def neg_ends_at(i: int) -> bool:
            """Whether the verb at token i opens a new request after a negation that has named what it avoids, with
            no comma or 'and' between (speech-to-text: "dont stop at the kiosk just go to the bench")."""
            text = tokens[i][0]
            if not (st.neg and (clause().avoided or (np and (st.det or set(np) & self._lexicon_words)))):
                return False
            if text in _AUXILIARIES or text in _COPULAS or text.endswith(("ing", "ed", "s")) or i == 0:
                return False
            before = tokens[i - 1]
            return before[0] in _INSTEAD_FOCUS | {"instead"} or (before[1] in ("noun", "word") and bool(np))

        def verb_ahead(i: int) -> bool:
            for tok in tokens[i + 1:]:
                if tok[1] == "hard":
                    return False
                if tok[1] in ("verb", "after", "before", "seq", "lead"):
                    return True
            return False

        def habitual(j: int) -> bool:
            """Whether a sentence at token j tells what someone does or did ('the shepherd sleeps in the hut', "the
            farmer's wife sells eggs at the shed", 'Tom sold ice cream at X', 'my uncle always parks by the gate'):
            a subject of words naming no park object, then (after 'always', 'usually', ...) a verb in the third
            person or the past that is no request ('needs', 'wants')."""
            start = j + (j < len(tokens) and tokens[j][1] == "det")
            for k in range(start + 1, min(start + 4, len(tokens))):
                subject = tokens[start:k]
                if any(t[1] != "word" or t[0] in self._lexicon_words | GENERIC | GOAL_WORDS | NO_PLACES | _HABITS
                       | {"robot", "route", "plan", "you", "it"} for t in subject):
                    return False
                if start == j and len(subject) > 1:
                    return False  # a bare subject is one name: 'Tom sold', 'Granny walks'
                v = k
                while v < len(tokens) and tokens[v][0] in _HABITS:
                    v += 1
                if v + 1 >= len(tokens) or tokens[v][0] in _COPULAS | _REQUESTING or tokens[v][1] not in (
                        "word", "verb", "noun") or tokens[v + 1][1] not in ("det", "weak", "prep", "word", "drop"):
                    continue
                verb = tokens[v][0]
                if verb in _PAST | _STORY_VERBS or (verb.endswith("s") and not verb.endswith("ss") and len(verb) > 3
                                                    and verb not in self._nouns) \
                        or (verb.endswith("ed") and len(verb) > 4) or (verb == "parks" and tokens[v][1] == "noun"):
                    return True
            return False

        def left_told(i: int) -> bool:
            """Whether the sentence from token i on tells of something left ('..., my daughter left her hat at X')."""
            return any(t[0] in _LEFT_VERBS for t in itertools.takewhile(lambda t: t[0] not in ".;!?", tokens[i:]))

        def story_ahead(i: int) -> bool:
            """Whether the sentence opened at token i tells of the past or of other people, not what to do: 'I
            parked my car near the kiosk', 'We got lost', 'My friend runs the news stand', 'The kids are at ...'."""
            j = i
            while j < len(tokens) and (tokens[j][1] == "drop" or tokens[j][0] in ("when", "while", "as")) \
                    and tokens[j][0] not in _SUBJECTS | {"you"} | PERSONS:
                j += 1  # 'yesterday', 'so', 'when I was here last week, I saw ...'
            if j + 2 < len(tokens) and j == i and tokens[j][1] == "word" and tokens[j][0].isalpha() \
                    and tokens[j + 1][0] == ":":
                j += 2  # a speaker's name ('Sam: Jo left her umbrella in the booth')
            elif tokens[i][0] in _GREETINGS and left_told(i):
                # round 25: a greeting with its address ('Hi team, someone left the crates at X')
                j = next((k + 1 for k in range(i + 1, min(i + 4, len(tokens))) if tokens[k][0] == ","), j)
            elif j + 1 < len(tokens) and j > i and tokens[j][0] == "," and (left_told(j) or all(
                    t[0] in _OPENERS for t in tokens[i:j])):
                # a greeting or an address ('Excuse me, my daughter left her hat on the slide'); round 24: a
                # speaker's opener ('Right, so the sheep got out ...')
                j += 1
            while j < len(tokens) and tokens[j][1] == "drop" and tokens[j][0] not in _SUBJECTS | {"you"} | PERSONS:
                j += 1
            if j + 1 < len(tokens) and tokens[j][0] in _LEFT_VERBS and tokens[j + 1][0] in _POSSESSIVES:
                return True  # the subject left out: 'dropped my gloves by the bale', 'forgot my hat at the kiosk'
            if j + 3 < len(tokens) and tokens[j][0] in _SUBJECTS | _PERFECT_SUBJECTS and tokens[j + 1][0] in _THINKING \
                    and tokens[j + 2][0] in _SUBJECTS | _PERFECT_SUBJECTS:
                j += 2  # 'I think I left my glasses at the table'

            if j < len(tokens) and tokens[j][0] in ("she's", "he's", "they're", "she'll", "he'll", "they'll"):
                return True  # 'she's wearing red': about someone else
            if any(t[0] in _REPORTING or (t[0] in ("want", "would like") and k + 1 < len(tokens)
                                          and tokens[k + 1][0] == "to") for k, t in enumerate(tokens[j:j + 4], j)):
                # 'the ranger told us to avoid X', 'my boss said to go to X'; round 26: 'the kids want to see X',
                # 'the class would like to visit X': the request, reported
                return False
            if j + 2 < len(tokens) and tokens[j][1] == "word" and tokens[j + 1][0] in _LEFT_VERBS \
                    and (tokens[j + 2][1] == "det" or (tokens[j + 2][0] in _POSSESSIVES)):
                return True  # 'Jo left the ladder at the gate': someone named, who left a thing somewhere
            if j + 1 < len(tokens) and tokens[j][0] in _PERFECT_SUBJECTS and tokens[j + 1][0] != "got":
                verb = tokens[j + 1][0]  # "I've left my glove at the signpost" (not "we've got to go")
                if verb in ("gone", "went") and j + 3 < len(tokens) and tokens[j + 2][0] == "and":
                    verb = tokens[j + 3][0]  # "I've gone and left my stick by the post"
                return verb in _PAST or (verb.endswith("ed") and len(verb) > 4)
            if j + 1 < len(tokens) and tokens[j][0] in _SUBJECTS | {"you"} | PERSONS:
                verb = tokens[j + 1][0]  # 'you' tells a story in the past only ('last time you went past ...')
                return verb in _PAST or (verb.endswith("ed") and len(verb) > 4)  # ('somebody left a bag by ...')
            if habitual(j):
                return True
            if j + 2 < len(tokens) and tokens[j][1] == "det" and tokens[j + 1][0] in PERSONS:
                return tokens[j + 2][1] in ("verb", "word") or tokens[j + 2][0] in _COPULAS | _PAST
            if j < len(tokens) and tokens[j][1] == "det":
                # 'My tractor broke down near the tower', 'the blue signpost blew down', 'the tower was repainted':
                # what happened to a thing, told in the past
                k = j + 1
                while k < len(tokens) and k <= j + 4 and tokens[k][1] in ("word", "noun"):
                    k += 1
                if k > j + 1 and k < len(tokens):
                    verb = tokens[k][0]
                    if verb in _STORY_VERBS or (verb in _LEFT_VERBS and k + 1 < len(tokens) and (
                            tokens[k + 1][0] in _POSSESSIVES or tokens[k + 1][1] == "det")):
                        return True  # ('my little girl left her teddy at the slide')
                    if verb in ("is", "has", "have") and k + 1 < len(tokens) and tokens[k + 1][0] == "been":
                        k += 1  # "the fountain's been drained", 'the bales have been moved'
                        verb = "was"
                    elif verb in ("has", "have") and k + 1 < len(tokens) and (
                            tokens[k + 1][0] in ("run", "gone", "broken", "fallen", "blown")
                            or (tokens[k + 1][0].endswith("ed") and len(tokens[k + 1][0]) > 4)):
                        # round 24: 'the ice cream stall has run out.': what has happened to it, a sentence that
                        # ends there (not 'the drop-off has moved: ...', which goes on to say where)
                        end = k + 2 + (k + 2 < len(tokens) and tokens[k + 2][0] in ("out", "off", "down", "away"))
                        return end >= len(tokens) or tokens[end][0] in (".", "!")
                    if verb in ("was", "were") and k + 1 < len(tokens):
                        nxt = tokens[k + 1][0]
                        return nxt in _STORY_VERBS or (nxt.endswith("ed") and len(nxt) > 4)
            return False

        def thing_placed(i: int) -> bool:
            """Round 22: whether the sentence opened at token i only tells where a thing is that a later 'bring it'
            fetches: 'My coat is in the blue car.' (a thing, 'is', a relation, and no more than a landmark's words
            up to the sentence's end)."""
            j = i
            if j >= len(tokens) or tokens[j][1] != "det":
                return False
            k = j + 1
            while k < len(tokens) and k <= j + 4 and tokens[k][1] in ("word", "noun"):
                k += 1
            if not (j + 1 < k < len(tokens) - 2 and tokens[k][0] in ("is", "are") and _is_thing(tokens[k - 1][0])):
                return False
            if tokens[k + 1][0] not in _RELATIONS or tokens[k + 1][0] in ("of", "to", "with"):
                return False
            # (round 23: or its comma: 'The cake box is in the black car, could you fetch it ...')
            ends = next((m for m in range(k, len(tokens)) if tokens[m][0] in ".;!?" or tokens[m][1] == "comma"),
                        len(tokens))
            fetched = any((tokens[m][0] in THING_VERBS or (tokens[m][0] == "take" and m + 2 < len(tokens)
                                                            and tokens[m + 2][0] in ("to", "back", "over")))
                          and tokens[m + 1][0] in ("it", "them")
                          for m in range(ends, len(tokens) - 1))  # ('... Bring it / take it to the fountain')
            return ends < len(tokens) and fetched and all(
                t[1] in ("det", "noun", "word", "rel", "weak") or t[0] in _RELATIONS for t in tokens[k + 1:ends])

        def remark_after_avoided(i: int) -> bool:
            """Round 23: whether token i is in a remark with its own 'is' / 'are' said after a comma that follows
            the landmark just avoided, in its sentence ("don't go past X, the ground is all wet around it")."""
            start = avoided_at["i"]
            if not start or any(t[0] in ".;!?" for t in tokens[start:i]):
                return False
            comma = next((k for k in range(i - 1, start - 1, -1) if tokens[k][1] == "comma"), None)
            return comma is not None and any(t[0] in _COPULAS for t in tokens[comma + 1:i])

        def looked_at_after(i: int) -> bool:
            """Round 23: whether the fault at token i ('is broken', 'is stuck') is what the same sentence then asks
            to look at or fix: 'The sign is broken, go look at it' (a visit, not a place to avoid)."""
            if tokens[i][0].split()[-1] not in _FAULTS:
                return False
            rest = list(itertools.takewhile(lambda t: t[0] not in ".;!?", tokens[i + 1:]))
            return any(t[0] in _CHECK_VERBS | _MENDING and any(u[0] in ("it", "them") for u in rest[k + 1:k + 4])
                       for k, t in enumerate(rest))

        def asked_whether(i: int) -> bool:
            """Round 23: whether the state word at token i is what a check asks about: 'check whether the gate is
            closed', 'see if the hut is locked' (a check verb, then 'whether' / 'if', in the sentence before it)."""
            j = i - 1
            while j > 0 and tokens[j][0] not in ("whether", "if") and tokens[j][0] not in ".;!?":
                j -= 1
            return j > 0 and tokens[j][0] in ("whether", "if") and tokens[j - 1][0] in _CHECK_VERBS | {"see"}

        def state_told(i: int) -> bool:
            """Whether the clause opened at token i (a determiner) tells what is going on with a thing or a person:
            'the key is under the mat', 'the tractor is coming through', 'the lads are playing by the bench'."""
            k = i + 1
            while k < len(tokens) and k <= i + 4 and tokens[k][1] in ("word", "noun"):
                k += 1
            if i + 1 < k < len(tokens) - 1 and tokens[k][0] in ("needs", "need") and tokens[k + 1][0].endswith("ing") \
                    and all(t[1] == "word" for t in tokens[i + 1:k]):
                return True  # round 23: '..., the pump needs fixing': why, said of a thing no park object
            if not (i + 1 < k < len(tokens) - 1 and tokens[k][0] in ("is", "are")):
                return False
            nxt = tokens[k + 1]
            return (nxt[0].endswith("ing") and len(nxt[0]) > 4 and nxt[1] in ("word", "verb")) \
                or (nxt[0] in _RELATIONS and nxt[0] not in ("of", "to", "at"))

        def imperative_at(i: int) -> bool:
            """Whether the verb at token i has no subject: a comma, 'and' or 'but' before it ('so', 'now' aside)."""
            j = i - 1
            while j >= 0 and tokens[j][1] == "drop" and tokens[j][0] not in _SUBJECTS:
                j -= 1
            return j >= 0 and tokens[j][1] in ("comma", "and", "but")

        def move_listed(pin: bool) -> bool:
            """'Go to the tank, the gate and the hut, with the hut first (last)': a landmark named again in its own
            list with a position word moves there, into a clause of its own; whether it was so."""
            c = clause()
            if len(c.phrases) < 3:
                return False
            again = c.phrases[-1][1]
            listed = next((m for _, m in c.phrases[:-1] if m.phrase == again.phrase), None)
            if listed is None:
                return False
            c.phrases = [(r, m) for r, m in c.phrases[:-1] if m is not listed]
            segments[-1].append(_Clause(phrases=[(listed.role, listed)], pin=pin, rel=None if pin else "first",
                                        started=True))
            st.reset()
            return True

        def fallback_ahead(i: int) -> bool:
            """Whether the sentence opened at token i gives a fallback for a route already named: 'Otherwise, ...',
            'If the statue is busy, go to the fountain instead', "If you can't find it, stop at the kiosk"; after a
            comma or 'but' when the sentence says 'instead' ('go to the kiosk, but if the queue is long, the booth
            instead'), and after 'but' when it says why ("..., but if it's shut go to the booth")."""
            mid_sentence = bool(i) and tokens[i - 1][0] not in ".;!?"
            if not any(c.phrases for segment in segments for c in segment) or (
                    mid_sentence and tokens[i - 1][1] not in ("comma", "but", "and")):
                return False
            if tokens[i][0] in ("otherwise", "alternatively"):
                return True
            for k, tok in enumerate(tokens[i + 1:], i + 1):
                if tok[0] in ".;!?":
                    return False
                # (', but if shut'; ', and if it isn't, ...': the state of what was named, said right after 'if')
                if tok[0] == "instead" or ((not mid_sentence or tokens[i - 1][1] == "but" or (
                        k <= i + 2 and tokens[i + 1][0] in ("it", "not", "they"))) and (
                        tok[1] in ("neg", "negshort", "negafter") or tok[0] in _FALLBACK_WORDS)):
                    return True
            return False

        positions = self._positions(tokens)
        pending_position: dict[str, int | None] = {"n": None}  # a label naming the position of the next landmark
        i = -1
        while i + 1 < len(tokens):
            i += 1
            text, kind, role = tokens[i]
            if i in positions:
                end, n, said_of_last = positions[i]
                if end > i or (said_of_last and np):  # 'stop number two': a label, no landmark
                    close_np()
                if said_of_last and memory["positive"] is not None:
                    memory["positive"].position = n
                elif not said_of_last:
                    pending_position["n"] = n
                if end > i:
                    i = end
                    continue
            if text in ".;!?":
                close_np()  # a fallback ends with its sentence
                sentences["read"] += 1
                sentences["bidden"], sentences["start"] = self._bids(tokens, i + 1), i + 1
                plan_b["on"] = story["on"] = story["mid"] = story["placed"] = False
            elif text == "instead" and plan_b["on"] and i + 1 < len(tokens) and (
                    tokens[i + 1][1] == "comma" or tokens[i + 1][0] in ("then", "and")):
                close_np()  # '..., if it is closed, the green kiosk instead, then the bus stop': the route goes on
                plan_b["on"] = False
            elif (i == 0 or tokens[i - 1][0] in ".;!?") and (story_ahead(i) or thing_placed(i)):
                st.existential = True  # 'Yesterday I parked my car near the kiosk.': the scene, not the route
                story["on"] = True
                # ('We had a picnic there and I think I left my sunglasses at the signpost')
                ends = next((k for k in range(i, len(tokens)) if tokens[k][0] in ".;!?"), len(tokens))
                story["placed"] = thing_placed(i)
                story["left"] = story["placed"] or any(t[0] in _LEFT_VERBS for t in tokens[i:ends])
            elif i > 2 and tokens[i - 1][1] == "comma" and kind == "det" and not (st.neg or plan_b["on"]) \
                    and any(m.sentence == sentences["read"] for segment in segments for c in segment
                            for _, m in c.phrases) and (story_ahead(i) or state_told(i)):
                close_np()  # 'Go to the hut, the key is under the mat': why, told after the stop; not the route
                st.existential = story["on"] = story["mid"] = True
                story["left"] = False
            elif story["mid"] and story["on"] and kind in ("hard", "next", "and", "after", "before") \
                    and text not in ".;!?" and tokens[i - 1][1] in ("comma", "and", "hard"):
                close_np()  # '..., the bench is behind it, then the gate': the route goes on
                story["on"] = story["mid"] = st.existential = False
            elif story["on"] and kind in ("verb", "way") and imperative_at(i):
                close_np()
                story["on"] = st.existential = False  # '..., so go there first': the request begins
            elif text in ("if", "otherwise", "alternatively") and fallback_ahead(i):
                plan_b["on"] = True
            elif text in ("otherwise", "alternatively", "failing that", "unless") and i and (
                    any(c.phrases for segment in segments for c in segment) or np):
                close_np()  # 'go to the kiosk if it's open, otherwise the booth', '... unless there's a queue'
                plan_b["on"] = True
                continue
            elif text in ("as", "while", "whilst") and i + 1 < len(tokens) and (st.neg or st.offneg) and (
                    tokens[i + 1][0] in ("you", "we") or tokens[i + 1][0].endswith("ing")):
                close_np()  # 'steer clear of the fence as you head to the container', 'keep off the lawn while
                st.neg, st.offneg = None, False  # driving to the gate': the negation ends, the way goes on
            elif text in ("while", "whilst") and i + 1 < len(tokens) and tokens[i + 1][0] in _SUBJECTS:
                close_np()
                st.existential = True  # 'take the little one to the slide while I wait at the bench': not the route
            if text in ("fell", "fallen") and story["on"] and np and _is_thing(np[-1]) and i + 1 < len(tokens) \
                    and tokens[i + 1][0] in _RELATIONS:
                continue  # round 23: 'my glasses fell near the statue': the thing, where it fell, one phrase
            if text in ("is", "are") and np and i + 2 < len(tokens) and tokens[i + 1][0] in _PLACE_HEDGES \
                    and tokens[i + 2][0] in _RELATIONS:
                i += 1  # 'the shed is over by the big rock': the relation belongs to the phrase
                continue
            if text in ("is", "are") and np and i + 1 < len(tokens) and (tokens[i + 1][0] in _RELATIONS or (
                    tokens[i + 1][0] == "parked" and i + 2 < len(tokens) and tokens[i + 2][0] in _RELATIONS)):
                continue  # 'whichever kiosk is closest to the gate'
            if text in ("that", "which", "that's", "which's", "who", "who's") and np:
                j = i + 1  # 'the bench that is near the statue': the relation belongs to the phrase
                while j < len(tokens) and tokens[j][0] in _BEING:
                    j += 1
                if j < len(tokens) and tokens[j][0] in self._adjectives and j > i + 1 and (
                        j + 1 == len(tokens) or tokens[j + 1][1] in ("comma", "hard", "and", "pin", "drop", "after",
                                                                     "before", "seq")
                        or tokens[j + 1][0] in _COPULAS | _COURTESIES):  # ('the hut that is red is your goal')
                    np.insert(len(np) - 1, tokens[j][0])  # 'the booth that is red': the red booth
                    i = j
                    continue
                if j + 1 < len(tokens) and tokens[j][0] == "parked" and tokens[j + 1][0] in _RELATIONS:
                    i = j - 1  # 'the car that's parked by the kiosk': 'parked by' is the relation
                    continue
                if j < len(tokens) and tokens[j][0] in _LOCATIVE_VERBS:
                    tokens[j] = (_LOCATIVE_VERBS[tokens[j][0]], "weak", GOAL)  # 'the bench that faces the fountain'
                    i = j - 1
                    continue
                if j < len(tokens) and tokens[j][0] in _RELATIONS:
                    i = j - 1
                    continue
            if text in _RELATIVES and (np or (text == "which" and memory["positive"] is not None and i + 1 < len(tokens)
                                              and tokens[i + 1][1] == "verb" and tokens[i + 1][0] not in _BEING)):
                # A relative clause: about a surface it describes the way ('the trail that runs past the hut'),
                # about a landmark it only describes the landmark ('the kiosk that sells papers', ', which sells').
                about_landmark = not np or (np[-1] not in SURFACES and bool(set(" ".join(np).split())
                                                                                  & self._lexicon_words))
                close_np()
                st.expect_verb = True
                st.relative = about_landmark
                continue
            if text == "back" and i and tokens[i - 1][1] in ("and", "hard") and not np and all(
                    t[1] == "drop" for t in itertools.takewhile(lambda t: t[0] not in ".;!?", tokens[i + 1:])):
                # (the sentence ends there: '..., and back. We are testing the tyres.')
                start = next((m for seg in segments for c in seg for r, m in c.phrases if r == START), None)
                if start is not None:  # 'from the bench to the fountain and back again': to the bench
                    add_landmark(_Mention(start.name, start.qualifier, start.head))
                    continue
            if text == "it" and len(np) > 1 and np[-1] in _RELATIONS:
                if "with" in np:
                    np.append(text)  # 'the cabin, the one with the tank behind it': 'it' is the cabin
                    continue
                np.pop()  # 'then to the car parked beside it': beside the stop just named, no qualifier
                while np and np[-1].endswith("ed") and np[-1] not in self._nouns:
                    np.pop()
                close_np()
                continue
            if text in ("there", "it"):
                clause().refers = True
            if text in ("it", "there", "them") and i and tokens[i - 1][0] == "back to" and not (st.neg or np) \
                    and memory["positive"] is not None:
                earlier = next((m for m in reversed(listed) if m.phrase != memory["positive"].phrase), None)
                if earlier is not None:  # 'the kiosk, then the statue, then back to it': where it came from
                    add_landmark(_Mention(earlier.name, earlier.qualifier, earlier.head))
                    memory["positive"] = memory["last"] = earlier
                    continue
            # round 24: "don't go that way" after a place just named avoids it as "don't go there" does
            that_way = text == "that" and i + 1 < len(tokens) and tokens[i + 1][0] == "way"
            going_there = text in ("go there", "head there", "get there") or (
                text in ("there", "that") and i and tokens[i - 1][0] in ("go", "drive", "walk", "head", "come", "going")
                and (text == "there" or that_way))
            after = i + 1 + that_way
            if going_there and st.neg and not st.keep_away and memory["last"] is not None and not np and (
                    after == len(tokens) or tokens[after][1] in ("hard", "comma") or tokens[after][0] == "at all"):
                avoid.append(self._place_of(memory["last"]) or memory["last"])  # 'the slide is wet; don't go there'
                if that_way:
                    i += 1  # ('way' said with it)
                continue
            if text in ("it", "them") and avoid and memory["last"] is avoid[-1] and not np \
                    and remark_after_avoided(i):
                continue  # round 23: "don't go past X, the ground is wet around it": the remark's 'it', no visit
            if text in ("it", "them") and (st.keep_away or st.offneg or (
                    tokens[i - 1][1] == "neg" and tokens[i - 1][0] in _LEAVE_OUT and not plan_b["on"])) \
                    and memory["last"] is not None and not np:
                # 'the pond is muddy, stay away from it' (not 'don't go through it'); 'the slide is wet, keep off
                # it'; 'there's a wedding at the statue, don't go near it': the statue
                avoid.append(self._place_of(memory["last"]) or memory["last"])
                continue
            referent = memory["last"]
            goes_there = kind == "way" and text in ("go there", "get there", "head there") and not clause().phrases
            refers_back = (text in ("it", "them", "there") and st.introduced) or goes_there
            thing = left_thing["thing"]
            if text in ("it", "them") and i and tokens[i - 1][0] in THING_VERBS and thing is not None \
                    and not (st.neg or np) and not any(thing is m for c in segments[-1] for _, m in c.phrases):
                add_landmark(thing)  # 'I left my thermos at the hut - silver, with a dent. Fetch it'
                thing.bidden = True  # ('Fetch it.' asks to go there, even as a sentence of its own)
                memory["last"] = memory["positive"] = thing
                left_thing["thing"] = None
                story["on"] = st.existential = False  # round 23: the request has begun ('... can you bring it to X')
                continue
            # round 24: 'a banner for the archway and another for the news stand. Take them both': what is carried
            # is all the story's list, not the people at its last place
            carried_all = text == "them" and referent is not None and tokens[i - 1][0] in _CARRYING and sum(
                scene_sentence[id(m)] == scene_sentence.get(id(referent)) for m in scene) > 1 and not any(
                referent is m for seg in segments for c in seg for _, m in c.phrases)  # (not once fetched)
            if text in ("them", "him", "her") and st.introduced and not (st.neg or np) and story["people_at"] \
                    and tokens[i - 1][0] not in _TELLING | {"for"} and not carried_all:
                # ('tell them it's lunchtime', 'grab it for him')
                add_landmark(story["people_at"])  # 'the kids are at the slide; go past the statue and meet them'
                memory["last"] = memory["positive"] = story["people_at"]
                continue
            introduced_only = referent is not None and (referent.soft_avoid or any(referent is m for m in scene))
            # ('... my gloves by the bin. Fetch them': the gloves, not the bin)
            fetched = referent is not None and text == "them" and _is_thing(referent.head.split()[-1])
            if refers_back and text != "it" and not fetched and introduced_only \
                    and self._place_of(referent) is not None:
                referent = self._place_of(referent)  # 'She left her scarf at the picnic table. Go there.'
            if refers_back and not (st.neg or np) and referent is not None and i + 1 < len(tokens) \
                    and tokens[i + 1][0] == "again":
                add_landmark(_Mention(referent.name, referent.qualifier, referent.head))  # 'then go there again'
                memory["positive"] = referent
                continue
            if refers_back and not (st.neg or np) and introduced_only:
                # "don't stop at the kiosk; go past it"; "there's a bench; stop there"; 'there are three things to
                # see: the fountain, the statue and the kiosk. Do them in that order': all of them
                together = [m for m in scene if scene_sentence[id(m)] == scene_sentence.get(id(referent))]
                for m in together if text == "them" and len(together) > 1 else [referent]:
                    add_landmark(m)
                memory["positive"] = referent
                continue
            if (text == "there's" or (text == "there" and i + 1 < len(tokens) and tokens[i + 1][0] in (
                    "is", "are", "should", "will", "might", "may", "must", "could", "ought"))) \
                    and not (np or clause().phrases):
                st.existential = True
                continue
            # ('park it by the bench': 'it' is an object there, not the subject of a description)
            if text in _DESCRIBERS and memory["positive"] is not None and not np and not plan_b["on"] \
                    and not (i and tokens[i - 1][1] == "verb"):  # (not the fallback's '..., stack it by X instead')
                j = i + 1  # 'It's next to the fountain.': a qualifier of the landmark just named
                while j < len(tokens) and (tokens[j][0] in _BEING | _HEDGES | {"there"} or (
                        tokens[j][1] == "comma" and tokens[j - 1][0] == "there")):
                    j += 1  # "it's there, next to the statue"
                if j < len(tokens) and tokens[j][0] in _ON_THE_WAY and text in ("it's", "it", "that's", "this"):
                    clause().rel = "way"  # 'Find the booth. It's past the bench.': the bench comes on the way
                    i = j - 1
                    continue
                if j < len(tokens) and tokens[j][0] in _PLACING_RELATIONS:
                    i = describe(memory["positive"], j)
                    continue
            counting = tokens[i + 1][0] == "next to" if i + 1 < len(tokens) else False
            counting = counting and any(t[0] in ("first", "firstly") for t in tokens[:i])  # 'first to X, next to Y'
            # round 26: 'the gate, the green one, by the hay bales': after a refinement 'by' places the landmark too
            refined = i >= 3 and tokens[i - 1][0] == "one" and "the" in (tokens[i - 2][0], tokens[i - 3][0])
            if kind == "comma" and i + 1 < len(tokens) and tokens[i + 1][0] in _PLACING_RELATIONS - (
                    set() if refined else {"by"}) and not st.neg and not counting:
                close_np()
                if any(memory["positive"] is m for _, m in clause().phrases):
                    i = describe(memory["positive"], i + 1)  # 'park by the fence, next to the container'
                    continue
            if st.relative and text in _ON_THE_WAY and not np:
                new_clause()
                clause().rel = "way"
                st.role = PATH
                st.introduced = True
                clause().started = True
                continue
            if text in ("no", "sorry", "oops", "nope", "wait") and i + 2 < len(tokens) \
                    and tokens[i + 1][1] in ("comma", "hard") and (clause().phrases or np or memory["positive"]) \
                    and (text != "wait" or (tokens[i + 1][1] == "comma" and tokens[i + 2][1] in ("det", "noun")
                                            and tokens[i - 1][1] in ("comma", "hard"))):
                # ('Wait. Then the statue', 'wait, then the statue', 'and wait, the statue is next': a stop)
                after_pause = next((tok for tok in tokens[i + 1:] if tok[1] not in ("comma", "hard")), None)
                if after_pause is not None and after_pause[1] in ("det", "noun"):
                    # 'first the shed. Hmm, no, the cabin.', 'the big shed, sorry, the small one', 'wait, the red one'
                    kind = "correct"
            denied_goal = None
            if (text in ("not", "not the", "not your") and i and tokens[i - 1][0] in _COPULAS) \
                    or text in ("isn't", "aren't"):
                denied_goal = self._denied_goal(tokens, i)  # 'the hay bale isn't the goal': its subject is avoided
                if denied_goal is not None or i + 1 == len(tokens) or tokens[i + 1][1] in ("hard", "comma"):
                    kind = "negafter"  # 'the statue is your goal; the fountain is not': its subject is avoided
                    clause().verb_mark = 0
            in_phrase = bool(np) or st.det
            if kind in ("pin", "first", "next") and text in ORDINALS and in_phrase and not np and i >= 2 \
                    and tokens[i - 1][0] == "the" and (tokens[i - 2][1] in ("noun", "word")
                                                       or tokens[i - 2][0] in _COPULAS) and (
                        i + 1 == len(tokens) or tokens[i + 1][1] in ("comma", "hard", "and")):
                st.det = in_phrase = False  # 'the fountain is the first stop, the kiosk the second': its position
            if kind in ("pin", "first", "next") and text in ORDINALS and in_phrase and not np and i + 2 < len(tokens) \
                    and tokens[i + 1][1] == "comma" and tokens[i + 2][1] in ("det", "noun"):
                st.det = in_phrase = False  # 'the last stop is the phone box; the first, the bench': a position
            if kind in ("pin", "first", "next") and text in ORDINALS | {"secondly", "thirdly"} and in_phrase and not np:
                kind = "word"  # 'the last kiosk', 'the first bench'
            if kind in ("hard", "comma") and correcting["earlier"] and (correcting["added"] or np):
                close_np()  # the correction's list ends here
                correcting["earlier"] = []
            if kind == "hard" and text == "and then" and clause().opener == "sub" and (clause().phrases or np) \
                    and tokens[i - 1][1] != "comma" and i + 1 < len(tokens) and tokens[i + 1][1] in ("det", "noun"):
                close_np()  # 'once you have passed the fountain and then the slide': one subordinate clause
            elif kind == "hard" or (kind == "next" and (not in_phrase or np)):  # '... fountain first, statue second'
                close_np()
                if clause().task and text not in ".;!?":
                    clause().pin = False  # 'your mission: go to the gate, then the shed'
                segments.append([_Clause(sentence=text in ".;!?")])
                st.reset()
            elif kind == "comma" and clause().positioned:
                new_clause()  # 'the fountain last, the statue first': each item with its own position
            elif kind in ("comma", "and") and (clause().opener == "sub" or clause().rel == "first") \
                    and (clause().phrases or np) and pair_ahead(i):
                new_clause()  # 'Gate after cabin, tank after gate': the next phrase heads its own clause
            elif kind == "comma":
                c = clause()
                if starts_clause(next_significant(i)):
                    c.ends_with_comma = True
                    new_clause(after_comma=True)
                elif (c.opener == "sub" and c.after_comma and (c.phrases or np) and not verb_ahead(i)
                      and next_significant(i) is not None and next_significant(i)[1] in ("det", "noun", "word")):
                    close_np()  # 'After the gate, the fountain': the fronted clause ends here
                    c.ends_with_comma = True
                    new_clause(after_comma=True)
                else:
                    close_np()
                    st.relative = False
                    st.listing = st.listing or text == ":"
                    if text == ":" and not any(t[1] == "comma" for t in tokens[sentences["start"]:i]):
                        # 'Perimeter check:', 'For the scarecrow competition:': a title, no place
                        title = [m for segment in segments for c in segment for _, m in c.phrases
                                 if m.sentence == sentences["read"]]
                        if not any(self._names_object(m.name.split()) for m in title):
                            for m in title:
                                unsay(m)
                    if c.verbs:  # 'go to the shed, the hut is locked': what follows has its own subject
                        c.verb_mark = len(c.phrases)
                    ahead = next_significant(i)
                    if st.neg == "short" or (text == ":" and st.neg and clause().avoided) or (
                            st.neg and text != ":" and self._subject_clause(tokens, i + 1)) or (
                            st.neg and ahead is not None and ahead[1] == "prep" and ahead[2] in (GOAL, START)) or (
                            st.neg and i + 1 < len(tokens) and tokens[i + 1][0] in _INSTEAD_FOCUS):
                        # 'everywhere except the fountain: the kiosk, ...'; ', avoiding X, to Y'; 'no need to visit
                        # the fountain, just the kiosk': what the focus word names is gone to
                        st.neg = None
                    if st.offneg and text != ":" and self._subject_clause(tokens, i + 1):
                        st.offneg = False  # 'keep off the meadow, the orchids are flowering': a remark of its own
            elif kind == "and":
                nxt = next_significant(i)
                if np and (all(w in self._adjectives for w in np) or ("between" in np and "and" not in np)):
                    np.append(text)  # 'black and white gate', 'the statue between the fountain and the kiosk'
                elif clause().kind != "main" and nxt is not None and nxt[1] == "verb" and nxt[0].endswith("ing"):
                    close_np()  # 'after visiting the kiosk and checking the booth': one subordinate clause
                    st.reset()
                    st.introduced = True
                elif st.neg and i + 2 < len(tokens) and tokens[i + 1][0] == "to" and tokens[i + 2][1] == "verb":
                    new_clause()  # 'avoid the slide and to go to the bench': the negation ends
                elif starts_clause(next_significant(i)) and next_significant(i)[1] not in ("negshort",):
                    # 'head to the tower and when you see the bales, turn left': a comma-ended subordinate clause
                    # after 'and' leads the clause after it, as after a comma
                    new_clause(after_comma=nxt is not None and nxt[1] in ("after", "before"))
                else:
                    close_np()
            elif kind == "or":
                close_np()
                st.alternative = not st.neg
            elif kind == "correct":
                close_np()
                wrong = memory["positive"]
                j = i - 1
                while j >= 0 and (tokens[j][1] in ("drop", "comma") or tokens[j][0] in ("actually", "no")):
                    j -= 1
                ahead = next((k for k in range(i + 1, len(tokens)) if tokens[k][0] in ".;!?"), len(tokens))
                if wrong is not None and (j < 0 or tokens[j][0] in ".;!?") and wrong.sentence < sentences["read"] \
                        and sum(t[1] == "noun" for t in tokens[i + 1:ahead]) > 1:
                    # 'Go to A, B and C. Actually, make that D and E.': a list for the whole sentence before
                    for m in [m for seg in segments for c in seg for _, m in c.phrases if m.sentence == wrong.sentence]:
                        unsay(m)
                    correcting["earlier"], correcting["added"] = [], 0
                    memory["positive"] = None
                    continue
                step = next((seg for seg in segments if any(m is wrong for c in seg for _, m in c.phrases)), [])
                read = [m for c in step for _, m in c.phrases]
                correcting["earlier"] = read[:next((k for k, m in enumerate(read) if m is wrong), 0)][::-1]
                correcting["added"] = 0
                unsay(wrong)
                memory["positive"] = None  # 'the shed by the gate... I mean the one by the tank': 'one' is a shed
            elif kind == "but":
                close_np()
                st.neg = None
                ahead = next_significant(i)
                if ahead is not None and ahead[0] in _STOP_VERBS and memory["heading"] is not None \
                        and memory["heading"] is memory["positive"]:
                    unsay(memory["heading"])  # 'head towards the shed, but stop at the bale': the shed is a heading
                if starts_clause(next_significant(i)):
                    new_clause()
            elif text in ("past", "beyond") and np and set(np) & _COUNTED and np[-1] not in _COUNTED:
                np.append(text)  # 'the third hay bale past the red post' is one landmark, as with 'after'
            elif kind == "after" and text == "after" and i + 1 < len(tokens) and tokens[i + 1][1] == "verb" \
                    and not tokens[i + 1][0].endswith("ing") and "'" not in tokens[i + 1][0] \
                    and tokens[i + 1][0] not in _AUXILIARIES:
                close_np()  # 'after go to the kiosk': afterwards
                segments.append([_Clause()])
                st.reset()
            elif kind == "before" and text == "before" and (clause().phrases or np) and (
                    next_significant(i) is None or next_significant(i)[1] == "hard"):
                close_np()
                clause().rel = clause().rel or "first"  # '... passed the statue before.': before the clause before
            elif kind in ("after", "before") and text in ("after", "before") and np and (
                    set(np) & _COUNTED or st.existential):  # 'there should be a signpost after the cabin': where
                np.append(text)  # 'the last kiosk before the gate' is one landmark
            elif kind in ("after", "before") or (kind == "seq" and text in ("until", "till", "until you")):
                if text in ("before", "prior to", "until", "till", "until you") and unsay_negation():
                    kind = "after"  # "don't pass the kiosk before you've seen the fountain": the fountain first
                elif kind == "seq":
                    new_clause()
                    st.role = role
                    st.introduced = True
                    clause().started = True
                    continue
                after_comma = not clause().started and (clause().after_comma or len(segments[-1]) == 1)
                if not clause().started and not clause().phrases:
                    clause().kind = kind
                    clause().after_comma = after_comma or clause().after_comma
                else:
                    new_clause(kind=kind)
                clause().opener = "sub"
                clause().marker = text
                if text in ("having first", "after first") and len(segments) > 1 and not segments[-1][0].sentence:
                    clause().rel = "sentence"  # 'to the booth, then the kiosk, having first visited X': X first
                elif text in ("having first", "after first") and len(segments[-1]) > 1:
                    clause().rel = "first"  # ', having first passed the slide': before the clause it follows
                clause().started = True
                st.introduced = True
            elif kind == "way" and text in ("between them", "in between them") and np and len(segments) > 1 \
                    and len(segments[-1]) == 1 and not segments[-1][0].sentence:
                close_np()  # '..., then the statue between them': a step of the sequence, and where the statue is
            elif kind == "way" and text == "on the way" and not (np or clause().phrases) and (
                    i + 1 == len(tokens) or tokens[i + 1][1] == "hard") and len(segments) > 2 and any(
                    c.phrases for c in segments[-2]) and any(c.phrases for c in segments[-3]):
                close_np()  # 'Head to the fountain. Go past the statue; it's on the way.': before the fountain
                next(c for c in reversed(segments[-2]) if c.phrases).rel = "way"
            elif kind == "way" and text.startswith("as you") and clause().phrases and _activity_before(tokens, i) \
                    and (next_significant(i) is None or next_significant(i)[1] == "hard"):
                close_np()  # round 19: '... then the white car and record video as you go': how, not where
            elif kind == "way" and text.startswith("as you") and (st.neg or st.offneg):
                close_np()  # 'stay away from the fountain as you go to the kiosk': the negation ends there
                st.neg, st.offneg = None, False
            elif kind in ("first", "before_ref", "way"):
                clause().positioned = clause().positioned or bool(np)  # 'the statue first, and ...'
                said_of_phrase = kind == "before_ref" and (bool(np) or tokens[i - 1][0] in ("comes", "come", "goes",
                                                                                         "is"))
                close_np()
                if kind == "first" and move_listed(pin=False):
                    continue
                said_of_subject = text.startswith(("is ", "comes ")) or tokens[i - 1][0] in _COPULAS | {"comes"}
                if said_of_subject and len(clause().phrases) > 1:
                    # 'the car is the final stop, and the booth is just before it': the booth alone goes before
                    segments[-1].append(_Clause(phrases=[clause().phrases.pop()], started=True))
                at_end = next_significant(i) is None or next_significant(i)[1] == "hard" or said_of_phrase
                if clause().phrases and not at_end and (kind == "before_ref" or text.startswith(("but", "actually"))):
                    new_clause()
                clause().rel = "way" if kind == "way" else "all" if text in _BEFORE_ALL else "first"
                clause().refers = clause().refers or "there" in text.split() or "it" in text.split()
            elif kind == "pin":
                # 'do the fountain last, ...', 'the shed is last, the gate first'
                # ('the kiosk should be visited last': said of the clause's subject, as after a copula)
                said_of_subject = tokens[i - 1][1] == "verb" and clause().verb_mark == len(clause().phrases)
                clause().positioned = clause().positioned or bool(np) or (
                    (tokens[i - 1][0] in _COPULAS or said_of_subject) and bool(clause().phrases))
                close_np()
                if move_listed(pin=True):
                    continue
                clause().pin = True
            elif kind == "purpose":
                if clause().phrases or np:
                    new_clause()
                close_np()
                st.neg = None  # 'avoiding the meadow, to get to the gate': what a purpose names is gone to
                clause().pin = True
                clause().opener = "purpose"
                st.role = role
                st.introduced = True
                clause().started = True
            elif kind == "reverse" and i and tokens[i - 1][1] == "negshort":
                close_np()  # 'that order, not the other way round': as given
            elif kind == "reverse":
                close_np()
                if len(segments) > 1 and sum(len(c.phrases) for c in segments[-1]) == 1:
                    segments.append([_Clause()])  # 'the fountain then the statue, swap those': all the steps before
                clause().reverse = True
            elif kind == "negshort" and i and tokens[i - 1][0] in ("that's", "which's", "that", "which", "who's") \
                    and i + 1 < len(tokens) and tokens[i + 1][1] in ("word", "negafter"):
                close_np()  # 'the bench that's not broken': a description, no negation
                i += 1
            elif kind in ("neg", "negshort"):
                close_np()
                st.neg = "long" if kind == "neg" else (st.neg or "short")
                st.existential = False  # 'there is no need to visit the fountain'
                st.keep_away = kind == "neg" and any(w in text for w in ("avoid", "away", "clear", "distance", "near",
                                                                         "detour", "rout"))  # ('route round it')
                # "don't stop at X", "don't go past X": a later 'stop there' makes X where the route ends
                st.soft_neg = kind == "neg" and any(w in text.split() for w in _STOP_VERBS | {"past", "beyond"})
                st.introduced = True
                clause().negated = True
                clause().started = True
            elif kind == "negafter" and (asked_whether(i) or looked_at_after(i)):
                close_np()  # round 23: 'check whether the gate is closed': the state checked, the gate visited
            elif kind == "negafter":
                close_np()  # 'the fountain is off limits': what was named since the clause's last verb
                since = clause().phrases[clause().verb_mark:]
                avoid.extend(m for _, m in since)
                del clause().phrases[clause().verb_mark:]
                if denied_goal is not None:
                    i = denied_goal  # the goal words name nothing
            elif kind == "offneg":
                close_np()
                st.offneg = True
            elif kind == "seq":
                new_clause()
                st.role = role
                st.introduced = True
                clause().started = True
            elif kind == "lead":
                close_np()
                if not clause().started:
                    clause().kind = "after"
                clause().opener = clause().opener or ("via" if text in ("via", "by way of") else "lead")
                clause().via_first = clause().via_first or (text in ("via", "by way of") and not clause().phrases)
                st.role = role
                st.introduced = True
                clause().started = True
            elif kind in ("prep", "weak", "rel"):
                if np and (text in _RELATIONS or (np[-1] in SURFACES and text in _SURFACE_RELATIONS)):
                    np.append(text)
                    continue
                close_np()
                st.copula = False
                if kind == "prep":
                    st.role = role
                    st.heading = text in ("towards", "toward", "in the direction of")
                elif kind == "weak":
                    st.weak = role
                st.introduced = True
                clause().started = True
            elif kind == "verb" and text.endswith("ing") and not clause().started and clause().after_comma \
                    and not clause().phrases and not np and (role != GOAL or (
                        text not in _PIN_VERBS | {"swing", "bring"} and len(segments[-1]) > 1
                        and any(r == GOAL for r, _ in segments[-1][-2].phrases))):
                # '..., making a detour round the fountain'; 'head to the cabin, stopping by the tank': on the way
                st.role = st.weak = None
                st.verb_role = PATH if role is None else role
                st.introduced = True
                if role == GOAL:
                    clause().rel = "way"  # a stop on the way: before the goal, after any start
                else:
                    clause().via_first = True
                clause().started = True
            elif kind == "verb" and not self._verb_is_noun(text, np, st.det, tokens[i + 1][1] if i + 1 < len(tokens)
                                                           else None):
                c = clause()
                if np and c.opener == "sub" and c.after_comma and not text.endswith(("ing", "ed")) \
                        and text not in _AUXILIARIES and (c.verbs or ((np[-1] in self._nouns or np[-1] in self._names)
                                                                      and not text.endswith("s"))):
                    # 'before you go to the cabin check the tank', 'after kiosk go fountain': the fronted clause
                    # ends at a verb (an imperative, not its subject's verb: 'once the kiosk comes into view')
                    c.ends_with_comma = True
                    new_clause(after_comma=True)
                elif c.opener == "purpose" and (c.phrases or np) and text not in _COPULAS and text not in _PIN_VERBS:
                    new_clause()  # 'to reach the shed you must first pass the bale': the purpose ends at its verb
                elif neg_ends_at(i):
                    new_clause()  # 'not the fountain go to the statue', unpunctuated: the negation ends
                clause().verbs += 1
                if text in _EVENT_VERBS and st.det and np and not set(np) & self._lexicon_words:
                    np.clear()  # 'after the rain stops': a subject, no landmark
                close_np(before_word=True)
                neg = st.neg
                st.role = st.weak = None
                st.verb_role = role
                st.neg, st.expect_verb = neg, False
                st.copula = text in _COPULAS
                st.becoming = text in _BECOMING
                # not 'have seen'; 'take him these nails': what is given to a person is no place
                st.activity = False
                st.thing = (text in THING_VERBS and i + 1 < len(tokens) and tokens[i + 1][1] == "det") or (
                    text in GIVE_VERBS and i + 2 < len(tokens) and tokens[i + 1][0] in _OBJECT_PRONOUNS - {"it", "you"}
                    and tokens[i + 2][1] == "det")
                st.introduced = True
                if text in _PIN_VERBS:
                    clause().pin = True
                clause().verb_mark = len(clause().phrases)
                clause().started = True
            elif kind == "drop" and np and text in _HEDGES | _UNSURE and i + 1 < len(tokens) \
                    and tokens[i + 1][0] in _RELATIONS:
                continue  # 'the shed right behind the bales', 'my keys maybe at the shelter': one phrase
            elif kind == "drop":
                # 'the second right' is a turn, 'the other side' a side: neither is 'the second / other kiosk'
                close_np(before_word=text in DIRECTIONS or text in GENERIC)
            elif kind == "det" and np and np[-1] in self._lexicon_words and clause().opener == "sub" \
                    and clause().after_comma and not clause().phrases and text not in ("that", "which"):
                close_np()  # 'and before the slide the fountain': a fronted clause ends without its comma
                clause().ends_with_comma = True
                new_clause(after_comma=True)
                st.det = True
            elif kind == "det":
                if np and np[-1] not in _RELATIONS | _SURFACE_RELATIONS | _COUNTED_FROM | {"and"}:
                    close_np(before_word=True)
                if np:
                    np.append("the" if text == "teh" else text)
                st.det = True
            elif kind == "word" and st.det and np and (np[-1] in self._nouns or text in _EVENT_VERBS) \
                    and text.endswith("s") \
                    and not text.endswith(("ss", "'s")) and text[:-1] not in self._lexicon_words \
                    and text[:-2] not in self._lexicon_words \
                    and not (_is_thing(text) and i - len(np) >= 2
                             and tokens[i - len(np) - 2][0] in _CARRYING | _LEFT_VERBS):  # ('dropped my car keys')
                if text in _EVENT_VERBS and not set(np) & self._lexicon_words:
                    np.clear()  # 'the bus leaves at five': a subject, no landmark
                close_np(before_word=True)  # 'the red car belongs to my wife', 'the gate closes at six': its verb
                st.role = st.weak = st.verb_role = None
                st.introduced = True
            else:  # a noun, an unknown word or a verb used as a noun: part of a landmark phrase
                nxt = tokens[i + 1][1] if i + 1 < len(tokens) else None
                then_det = nxt == "det" or (i + 2 < len(tokens) and tokens[i + 1][0] in ("up", "out", "down", "off")
                                            and tokens[i + 2][1] == "det")
                if kind == "word" and not np and not st.det and then_det and i and tokens[i - 1][0] in ("to", "and") \
                        and not self._names_object([text]) and text not in self._lexicon_words \
                        and not (text.endswith("ed") and not text.endswith("eed")):
                    # 'to catch the bus', 'and fill up the bucket': a verb, whose object is a thing, not a place
                    # (not a past participle: 'and toured the silo' visits it)
                    st.role = st.weak = st.verb_role = None
                    st.thing = st.introduced = True
                    clause().started = True
                    continue
                if kind == "word" and not np and not st.det and st.copula and text in _PARKED \
                        and i + 1 < len(tokens) and tokens[i + 1][1] in ("weak", "prep", "drop"):
                    continue  # round 24: "he's parked right behind the car": where he is, 'parked' no name
                opens = not clause().started or (i > 0 and tokens[i - 1][0] in (":", ";"))  # ('Job: lock the gate')
                if kind == "word" and not np and not st.det and (
                        st.expect_verb or (not clause().started and nxt in ("det", "prep", "weak", "drop", "lead"))
                        or (opens and then_det)
                        or (text.endswith("ing") and nxt in ("det", "prep", "weak", "lead"))
                        or (i + 1 < len(tokens) and tokens[i + 1][0] in _OBJECT_PRONOUNS)
                        or (i and tokens[i - 1][0] in _SUBJECTS | {"it", "you"})
                        or (i > 1 and tokens[i - 1][1] == "and" and tokens[i - 2][0] in _GO_AND)
                        or (text.endswith("ed") and i and tokens[i - 1][0] in _HAVE)):
                    # An unknown word opening a clause before an article or preposition is an imperative verb, and
                    # so is one before an object pronoun ('sorry to bother you'). One opening a clause before an
                    # article is an activity ('fill the jerrycans at the tank', 'lock the padlock on the gate'):
                    # an object it places by a relation is a thing, the place the relation's ('pay the barn a
                    # visit' keeps the barn).
                    st.role = st.weak = st.verb_role = None
                    st.expect_verb = st.thing = False
                    st.activity = then_det and opens and not text.endswith(("ing", "ed", "s"))
                    st.introduced = True
                    clause().started = True
                    continue
                np.append(text)
                clause().started = True
        close_np()
        return segments, avoid, stay_on, scene

    @staticmethod
    def _positions(tokens: list[tuple[str, str, int | None]]) -> dict[int, tuple[int, int, bool]]:
        """Position labels, by their first token: (their last token, the position, whether said of the landmark
        before: 'the kiosk is stop two', 'the gate the first') or of the one after ('the first stop is the gate').
        'stop number two', 'stop 2', 'is number one'; 'the first stop', 'the last is', 'with X in between'."""
        out: dict[int, tuple[int, int, bool]] = {}
        for i, (text, kind, _) in enumerate(tokens):
            nxt = tokens[i + 1] if i + 1 < len(tokens) else None
            start, end = i, i
            if text == "in between" and i and (tokens[i - 1][1] in ("noun", "word") or (
                    i > 1 and tokens[i - 1][0] in _COMES and tokens[i - 2][1] in ("noun", "word"))):
                out[i] = (i, 50, True)  # 'with the slide in between', 'and the slide comes in between'
                continue
            if text == "is the last":
                out[i] = (i, 99, True)  # one cue: 'the kiosk is the last (one)'
                continue
            if text in ("stop", "number") and nxt is not None and (nxt[0] == "number" or nxt[0] in _CARDINALS):
                if text == "number" and not (i and tokens[i - 1][0] in _COPULAS):
                    continue  # ('bus number 5')
                end = i + 1 if nxt[0] in _CARDINALS else i + 2
                if end >= len(tokens) or tokens[end][0] not in _CARDINALS:
                    continue
                n = _POSITIONS[tokens[end][0]]
            elif text in _POSITIONS and text not in _CARDINALS and i and tokens[i - 1][0] in ("the", "your", "my",
                                                                                               "our"):
                one = nxt is not None and nxt[0] == "one"  # 'the fountain is the second one'
                if not (one or nxt is None or nxt[0] in _POSITION_NOUNS or nxt[1] in ("comma", "hard", "det")
                        or nxt[0] in _COPULAS):
                    continue  # 'the first bench' is a landmark
                start, n = i - 1, _POSITIONS[text]
                if one:  # a label, not 'the second [fountain]' (the last one still pins: 'is the last one')
                    end = i if text in ("last", "final") else i + 1
            else:
                continue
            before = tokens[start - 1] if start else None
            said_of_last = before is not None and (before[0] in _COPULAS | {"comes", "goes"}
                                                   or before[1] in ("noun", "word"))
            if said_of_last or text in ("stop", "number") or not (end > i and tokens[end][0] == "one"):
                # ('the bench, the first one': which; 'stop number one is X' is a label)
                out[i] = (end, n, said_of_last)
        return out

    @staticmethod
    def _denied_goal(tokens: list[tuple[str, str, int | None]], i: int) -> int | None:
        """The last token of a goal denied by the negation at `i` ('is not the goal', "isn't your final
        destination", 'is not where you stop'), when the goal words end the clause; None otherwise."""
        j = i + 1
        while j < len(tokens) and (tokens[j][1] == "det" or tokens[j][0] in _GOAL_MODIFIERS):
            j += 1
        if j < len(tokens) and (tokens[j][0] in GOAL_WORDS - TASK_WORDS or tokens[j][0].startswith("where ")) and (
                j + 1 == len(tokens) or tokens[j + 1][1] in ("hard", "comma")):
            return j
        return None

    def _not_a_place(self, name: list[str], thing_object: bool) -> bool:
        """Whether a phrase naming no catalogue object names no place either: a person ('the man at the kiosk'), a
        thing ('a photo at the statue') or one a verb takes ('grab a coffee at the kiosk'), or a generic word however
        described ('a sunny day', 'a quick stop'); the place is then its qualifier's object, if any."""
        if (name[-1] in PERSONS or name[-1] in EVENTS) and "of" not in name:
            return True  # 'the kiosk man', 'the cabin inspection' (not 'the statue of the man')
        return not self._names_object(name) and (_is_thing(name[-1]) or thing_object or (
            name[-1] in NO_PLACES and not set(name) & self._lexicon_words))

    def _carried(self, name: list[str]) -> bool:
        """Whether a phrase is headed by a thing's word that the catalogue also has, with no catalogue word before
        it: 'the cool box', 'the cash box', 'a crate' are carried (not 'the phone box'), unless a way's word leads
        to it. Round 23: a thing's word the catalogue lacks is carried whatever is before it ('the water bottles')."""
        return _is_thing(name[-1]) and (not set(name[:-1]) & self._lexicon_words
                                        or not {name[-1], name[-1].rstrip("s")} & self._lexicon_words)

    def _placed_thing(self, name: list[str], qualifier: list[str]) -> bool:
        """Whether a phrase naming no park object is at or on one the catalogue names ('the balloons at the slide',
        'the tarp on the hay bale', 'the shelf in the hut'); a relation that places, 'the gazebo near the pond',
        keeps the phrase."""
        if qualifier[:1] not in (["at"], ["on"], ["in"], ["inside"], ["under"], ["between"]) \
                or ((self._names_object(name) or set(name) & self._lexicon_words) and not self._carried(name)):
            return False
        related = self._related_object(qualifier)
        return related is not None and self._names_object(related[0])

    def _names_object(self, words: list[str]) -> bool:
        """Whether a catalogue object's noun is among the words ('snack' alone names none)."""
        return any(w in self._nouns or w.rstrip("s") in self._nouns for w in words)

    def _related_object(self, qualifier: list[str]) -> tuple[list[str], list[str]] | None:
        """The object a relation names ('near the kiosk'), as its name and its own qualifier; None if none, or if
        what it names is no place ('on Saturday', 'on a bearing of 040', 'with the kids')."""
        rest = next((qualifier[n:] for n in (4, 3, 2, 1) if " ".join(qualifier[:n]) in _RELATIONS), qualifier)
        while rest and rest[0] in ARTICLES:
            rest = rest[1:]
        if not rest:
            return None
        name, own = self._split(rest)
        if qualifier[:1] == ["with"] and name and (name[-1] in EVENTS or (
                "of" in name and _is_thing(name[name.index("of") - 1]))):
            return None  # 'the archway with the delivery', 'the stall with a box of cupcakes': what is brought
        if not name or (not self._names_object(name) and (
                name[-1] in NO_PLACES or name[-1].isdigit()
                or (qualifier[:1] == ["with"] and (name[-1] in PERSONS or _is_thing(name[-1]))))):
            return None
        return name, own

    def _place_of(self, thing: _Mention) -> _Mention | None:
        """Where a thing that is no landmark is ('the keys near the slide': the slide), when its qualifier says."""
        related = self._related_object(thing.qualifier.split())
        if self._names_object(thing.name.split()) or related is None:
            return None
        name, qualifier = related
        return _Mention(" ".join(name), " ".join(qualifier), " ".join(self._head(name)))

    def _verb_is_noun(self, verb: str, np: list[str], det: bool, next_kind: str | None) -> bool:
        """Whether a verb word is a noun here: a catalogue noun inside a phrase ('the bus stop'), a word between two
        nouns ('car park sign'), or right after an article unless a preposition follows ('the finish is ...', not
        'have a look at')."""
        if np:  # 'car park sign': a verb word between two catalogue words
            return (verb in self._names or verb in SURFACES or (next_kind == "noun" and np[-1] in self._lexicon_words
                                                                 and verb not in _NEVER_NOUNS)
                    or (np[-1] in ARTICLES and next_kind in ("word", "noun", "hard", "comma", None)
                        and verb not in _AUXILIARIES)
                    or (verb in self._nouns and np[-1] in ORDINALS | {"final"}))  # 'your last stop is ...'
        return det and verb not in _AUXILIARIES and (verb in SURFACES or verb in self._nouns
                                                     or next_kind not in ("prep", "weak", "lead"))

    def _refines(self, previous: _Mention, name: list[str]) -> bool:
        """Whether 'the ADJ one' adds to `previous` rather than naming another: previous has no word of the same
        kind (colour, size, ordinal) and is the last landmark read."""
        def kinds(words: list[str]) -> set[str]:
            return {"colour" if w in COLOUR_WORDS else "size" if w in SIZE_WORDS else "ordinal" if w in ORDINALS
                    else "other" for w in words}
        added = kinds([w for w in name if w not in previous.head.split()])
        had = kinds([w for w in previous.name.split() if w not in previous.head.split()])
        return not (added & had)

    @staticmethod
    def _restates(previous: _Mention, mention: _Mention) -> bool:
        """Whether `mention` names `previous` again: with more words (its name holds previous's and its head is
        previous's: 'phone booth' after 'booth'), with a qualifier added to the same name, or word for word, as a
        speaker repeats a name while finding the next words ('the statue, the statue, yes the grey one')."""
        words = [_SAME_SIZE.get(w, w) for w in mention.name.split()]  # 'the big one, yeah the large fountain'
        earlier = [_SAME_SIZE.get(w, w) for w in previous.name.split()]
        if not set(earlier) <= set(words) or (words[-1] != earlier[-1] and words[:len(earlier)] != earlier):
            return False  # (not 'the hay, the hay bale': a name said whole)
        return len(words) > len(earlier) or bool(mention.qualifier and not previous.qualifier) or (
            words == earlier and mention.qualifier == previous.qualifier)

    @staticmethod
    def _hosts(clauses: list[_Clause]) -> dict[int, int]:
        """For each subordinate clause of a step (by index), the main clause it hangs on; settles first which
        clauses are main."""
        for c in clauses:  # '..., go via the kiosk': a main clause of passed landmarks only hangs on its neighbour
            if c.kind == "main" and c.via_first and c.phrases and all(r == PATH for r, _ in c.phrases) and any(
                    o.phrases and o.kind == "main" and o is not c for o in clauses):
                c.kind = "after"
        for c, nxt in zip(clauses, clauses[1:]):  # 'Stop when you see the panels': the 'when' clause says where
            if c.kind == "main" and not c.phrases and not c.negated and nxt.kind == "after" \
                    and nxt.marker in _WHEN and not nxt.after_comma:
                nxt.kind = "main"
            # '..., and when you see the gate, stop.': the place the 'when' clause names is where the next one acts
            if c.kind == "after" and c.marker in _WHEN and c.ends_with_comma and c.phrases \
                    and nxt.kind == "main" and not nxt.phrases and not nxt.negated:
                c.kind = "main"
        mains = [k for k, c in enumerate(clauses) if c.kind == "main"]
        if not mains:
            return {}
        # A subordinate clause does not hang on a clause that only says what to avoid.
        candidates = [k for k in mains if clauses[k].phrases or not clauses[k].negated] or mains
        hosts: dict[int, int] = {}
        for k, c in enumerate(clauses):
            if c.kind == "main":
                continue
            prev_main = max((m for m in candidates if m < k), default=None)
            next_main = min((m for m in candidates if m > k), default=None)
            if prev_main is None or next_main is None:
                host = next_main if prev_main is None else prev_main
            else:
                # ', after passing the hut,' hangs on what follows; ', having passed the post,' on what it follows
                enclosed = c.after_comma and c.ends_with_comma and clauses[next_main].phrases
                # ', and on the way back to the shelter stop by the fountain': what follows is done on that way
                on_way = c.kind == "before" and c.after_comma and " way " in f" {c.marker} " \
                    and clauses[next_main].phrases
                host = next_main if (enclosed and not c.marker.startswith("having")) or on_way else prev_main
            hosts[k] = host
            if c.kind == "before" and c.refers and not c.phrases:
                clauses[host].rel = clauses[host].rel or "first"
            if c.kind == "after" and clauses[host].refers and not clauses[host].phrases:
                c.rel = c.rel or "way"  # 'take me there after the fountain': before the place 'there' names
        return hosts

    @staticmethod
    def _order(clauses: list[_Clause], hosts: dict[int, int]) -> list[_Clause]:
        """Travel order of a step's clauses: subordinate clauses placed around the main clause they hang on."""
        mains = [k for k, c in enumerate(clauses) if c.kind == "main"]
        if not mains:
            return list(clauses)
        before_host: dict[int, list[int]] = {k: [] for k in mains}
        after_host: dict[int, list[int]] = {k: [] for k in mains}
        for k, host in hosts.items():
            (before_host if clauses[k].kind == "after" else after_host)[host].append(k)
        order: list[_Clause] = []
        for m in mains:
            order.extend(clauses[k] for k in before_host[m])
            order.append(clauses[m])
            order.extend(clauses[k] for k in after_host[m])
        return order

    def _assemble(self, segments: list[list[_Clause]]) -> list[_Mention]:
        """The route's landmarks from the steps' clauses (see the module docstring, 3)."""
        placed: list[_Mention] = []
        pinned: list[_Mention] = []
        before_in_text: dict[int, list[_Mention]] = {}  # per clause, the landmarks of the last clause before it
        last: list[_Mention] = []
        last_roles: list[str] = []  # the roles of the last step with landmarks
        for k, segment in enumerate(segments):
            for c in segment:
                before_in_text[id(c)] = last
                last = c.ordered() or last
            with_landmarks = [c for c in segment if c.phrases]
            # '... the gate. But go via the cabin.'; not after a step that only says where to start ('Start at the
            # bus stop. Via the signpost.'): what is passed comes after the start
            after_start = bool(last_roles) and all(r == START for r in last_roles)
            if with_landmarks:
                last_roles = [r for c in with_landmarks for r, _ in c.phrases]
            after_start = after_start and not any(c.refers for c in segment)  # '...; get me there via X'
            if k and segment[0].sentence and with_landmarks and not after_start and all(
                    c.opener == "via" and not c.rel and all(r != GOAL for r, _ in c.phrases) for c in with_landmarks):
                for c in with_landmarks:  # '... the gate. But go via the cabin.'
                    c.rel = "way"
        self._trailing_pass_on_the_way(segments)
        last_step: tuple[int, int] = (0, 0)  # where the last step with landmarks went in `placed`
        sentence_start = 0  # where the current sentence's first step went in `placed`
        for k, segment in enumerate(segments):
            if k == 0 or segment[0].sentence:
                sentence_start = len(placed)
            if any(c.reverse for c in segment) and not any(c.phrases for c in segment):
                start, end = last_step  # 'Go to the gate and the tank. Wait, the other way round.'
                if end - start < 2:
                    start = 0  # 'the fountain, then the statue - no, swap those': the steps before, all of them
                placed[start:end] = placed[start:end][::-1]
                continue
            placed_before = len(placed)
            starts = [c for c in segment if c.phrases]
            if k and segment[0].sentence and placed and len(starts) == 1 and starts[0].kind == "main" \
                    and not starts[0].pin and all(r == START for r, _ in starts[0].phrases):
                # '... the gate. Start from the hay bale.': a sentence naming only where to start starts the route
                names = {m.phrase for _, m in starts[0].phrases}
                placed[:] = starts[0].ordered() + [m for m in placed if m.phrase not in names]
                continue
            # A subordinate clause naming only landmarks read before anchors its host: 'and before the hay bale, the
            # signpost' puts the signpost before the hay bale, 'and the fountain after the statue' after the statue.
            hosts = self._hosts(segment)
            anchors: dict[int, tuple[_Mention, int]] = {}  # host clause -> (landmark, 0: before it, 1: after it)
            moved: set[int] = set()  # host clauses naming landmarks already placed, which they move
            known = {m.phrase: m for m in placed + pinned}
            in_subordinate: set[str] = set()  # the landmarks this step's subordinate clauses named so far
            for idx, c in enumerate(segment):
                back = " back " in f" {c.marker} "  # 'on the way back to the shelter': a return, no anchor
                if c.kind in ("before", "after") and c.phrases and all(m.phrase in known for _, m in c.phrases) \
                        and not back:
                    if c.kind == "before":
                        host = next((o for o in segment[idx + 1:] if o.kind == "main" and o.phrases), None)
                        if host is None and idx in hosts and segment[hosts[idx]].phrases:
                            host = segment[hosts[idx]]  # '..., but the tree before the bench': it moves
                            moved.add(id(host))
                    else:
                        host = segment[hosts[idx]] if idx in hosts and segment[hosts[idx]].phrases else None
                    if host is not None:
                        anchor = c.ordered()[0 if c.kind == "before" else -1]
                        anchors[id(host)] = (known[anchor.phrase], int(c.kind == "after"))
                        c.phrases.clear()
                elif c.kind == "main" and len(c.phrases) == 1 and c.phrases[0][1].phrase in in_subordinate:
                    # 'the gate after the fountain, and the fountain after the kiosk': the fountain named again
                    # places what its own subordinate clause names, next to where it already is
                    subs = [segment[j] for j, h in hosts.items() if h == idx and segment[j].phrases
                            and not any(m.phrase in known for _, m in segment[j].phrases)]
                    if len(subs) == 1 and subs[0].kind in ("before", "after"):
                        anchors[id(subs[0])] = (known[c.phrases[0][1].phrase], int(subs[0].kind == "before"))
                        c.phrases.clear()
                known.update((m.phrase, m) for _, m in c.phrases if m.phrase not in known)
                if c.kind in ("before", "after"):
                    in_subordinate.update(m.phrase for _, m in c.phrases)
            clauses = self._order(segment, hosts)
            # 'End: cabin | Start: gate | Via: hay bale': a clause naming only where to start goes first
            start = next((c for c in clauses if c.kind == "main" and not c.pin and c.phrases
                          and all(r == START for r, _ in c.phrases)), None)
            if start is not None:
                clauses = [start] + [c for c in clauses if c is not start]
            if any(c.reverse for c in clauses):
                merged = [m for c in clauses for m in c.ordered()][::-1]
                clauses = [_Clause(phrases=[(GOAL, m) for m in merged])]
            if any(c.phrases for c in clauses) and not any(c.pin for c in clauses):
                last_step = (placed_before, len(placed) + sum(len(c.phrases) for c in clauses))
            for c in clauses:
                landmarks = c.ordered()
                previous = before_in_text.get(id(c), [])
                if c.pin and landmarks:
                    pinned.extend(landmarks)
                    continue
                if not landmarks:
                    continue
                if id(c) in anchors:
                    anchor, offset = anchors[id(c)]
                    names = {m.phrase for m in landmarks}
                    if id(c) in moved and anchor.phrase not in names and names <= {m.phrase for m in placed}:
                        placed[:] = [m for m in placed if m.phrase not in names]
                    at = self._index(placed, anchor) + offset
                    placed[at:at] = landmarks
                elif c.rel == "all":
                    placed[:0] = landmarks  # 'but before both of those, the gate'
                elif c.rel == "sentence":
                    placed[sentence_start:sentence_start] = landmarks
                elif c.rel == "first" and previous and [m.phrase for m in placed[:len(landmarks)]] == [
                        m.phrase for m in landmarks]:
                    continue  # 'Visit the cistern, then the shed. Cistern first, remember!': first already
                elif c.rel == "first" and previous:
                    names = {m.phrase for m in landmarks}
                    at = self._index(placed, previous[0])  # len(placed) when previous is the pinned goal
                    if names <= {m.phrase for m in placed}:
                        placed[:] = [m for m in placed if m.phrase not in names]  # 'but visit the statue first'
                        # 'Visit the statue. Visit the kiosk. But visit the kiosk first.': before the step before
                        at = max(at - 1, 0) if previous[0].phrase in names else self._index(placed, previous[0])
                    placed[at:at] = landmarks
                elif c.rel == "way" and previous and not pinned:
                    at = self._index(placed, previous[-1])
                    placed[at:at] = landmarks
                else:
                    placed.extend(landmarks)
        goal_names = {m.phrase for m in pinned} | {m.head for m in pinned}
        # A start named again as the goal ('begin at the bus stop, ..., finish at the bus stop') is a round trip.
        # ('..., and finish back at the kiosk' goes back to it)
        returns = {m.phrase for m in pinned if m.again}
        route = [m for m in placed if not (pinned and m.phrase in goal_names and m.role != START
                                           and m.phrase not in returns)] + pinned
        out: list[_Mention] = []
        for m in route:
            # 'The shed is near the gate. Go to the shed.', 'a big tree ... go to the tree': a bare mention right
            # after is the same landmark
            words = m.name.split()
            if not out or (out[-1].phrase != m.phrase and (m.qualifier or words != out[-1].name.split()[-len(words):])):
                out.append(m)
        return out

    @staticmethod
    def _trailing_pass_on_the_way(segments: list[list[_Clause]]) -> None:
        """'Go to the slide, ..., and pass the statue': a last clause that only passes landmarks, after a clause
        going to one in the same step, passes them on the way to it (a 'then' or a later stop keeps the order)."""
        with_landmarks = [[c for c in segment if c.phrases] for segment in segments]
        last = next((cs for cs in reversed(with_landmarks) if cs), [])
        if len(last) > 1 and last[-1].kind == last[-2].kind == "main" and not (last[-1].rel or last[-1].pin) \
                and all(r == PATH for r, _ in last[-1].phrases) and last[-2].ordered()[-1].role == GOAL:
            last[-1].rel = "way"

    @staticmethod
    def _index(items: list[_Mention], target: _Mention) -> int:
        for k, m in enumerate(items):
            if m is target:
                return k
        return len(items)


__all__ = ["GOAL", "PATH", "START", "RuleBasedExtractor"]
