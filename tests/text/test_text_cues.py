"""Line-level reading of chat: phrases, surprise cues, dismay, post-intensifiers, calm lines.

A small dictionary written here (like test_text_analysis.py) so every weight is known.
"""

from __future__ import annotations

import pytest

from streamer.text.analysis import TextAnalysis, TextAnalyzer
from streamer.text.rules import default_rules

_WORDS = (
    "happy", "sad", "angry", "surprised", "astonished", "amazed", "laugh", "hilarious",
    "horror", "update", "kill", "dragon", "start", "ending", "gem", "needs", "dismay",
    "game", "beat", "try", "first", "disgusting", "repulsive", "toilet", "level", "scary",
    "mode", "hard", "cry", "make", "healer", "joy", "afraid", "scared", "annoyed", "mad",
    "furious", "creepy", "uneasy", "nausea", "delightful", "party", "surprise",
)
LEXICON = {w: w for w in _WORDS} | {"made": "make", "harder": "hard"}


def read(text: str) -> TextAnalysis:
    return TextAnalyzer(LEXICON.get).analyse(text)


def lemmas(text: str) -> list[str]:
    return [t.lemma for t in read(text).terms]


def test_interrobang_and_question_runs_are_surprise() -> None:
    surprise = default_rules().surprise
    assert surprise is not None
    r = read("game?!")
    assert lemmas("game?!")[1:] == list(surprise.words)
    assert "?! (surprised)" in r.words
    # "??" is a weaker cue, a plain "?" none
    strong = {t.lemma: t.weight for t in read("game?!").terms}["surprised"]
    weak = {t.lemma: t.weight for t in read("game??").terms}["surprised"]
    assert weak < strong
    assert "surprised" not in lemmas("game?")


def test_shouted_question_words_are_surprise_cues() -> None:
    assert lemmas("HOW") == ["surprised", "astonished"]
    assert read("WHAT").words == ("WHAT (surprised)", "WHAT (astonished)")
    assert read("how").empty  # lower case: a function word
    assert read("WAIT WHAT HOW").terms  # "wait what" phrase plus the HOW cue
    assert lemmas("WAIT WHAT HOW").count("surprised") == 2


def test_phrases_are_read_whole_and_never_negated() -> None:
    # "no way" / "can't believe" are surprise, not "not way" / "not believe"
    assert lemmas("no way") == ["amazed", "astonished"]
    assert lemmas("WHAT NO WAY")[-2:] == ["amazed", "astonished"]
    assert lemmas("no waaaay") == ["amazed", "astonished"]  # runs folded
    r = read("I can't believe you beat it first try")
    assert r.words[:2] == ("astonished", "amazed")
    assert all(not w.startswith("not ") for w in r.words)
    assert lemmas("can't stop laughing") == ["laugh", "hilarious"]
    assert read("not gonna lie, happy").words == ("happy",)
    # a phrase match does not leak: "no" elsewhere still negates
    assert read("no happy").words == ("not happy",)


def test_elongated_no_is_dismay_not_negation() -> None:
    assert read("nooo he died again").words[:2] == ("sad", "dismay")
    assert read("nooooooo").words == ("sad", "dismay")


def test_post_intensifiers_multiply_the_item_before() -> None:
    plain = {t.lemma: t.weight for t in read("mad").terms}
    boosted = {t.lemma: t.weight for t in read("mad af").terms}
    assert boosted["mad"] == pytest.approx(1.5 * plain["mad"])
    assert read("creepy as hell").words == ("afraid", "uneasy")  # "as hell" read, not "hell"


def test_bot_commands_read_as_nothing() -> None:
    r = read("!discord")
    assert r.empty and r.unknown == () and r.register == "command"
    assert read("! happy").words == ("happy",)  # a lone "!" is punctuation


def test_questions_and_game_talk_stay_calm_unless_marked() -> None:
    calm = default_rules().calm
    assert calm is not None
    q = read("how do you kill the dragon at the start?")
    assert q.register == "question" and q.strength == pytest.approx(calm.question)
    assert read("is the horror update out yet").register == "question"
    # a greeting before the question word does not hide the question
    assert read("hello chat what game is this").register == "question"
    # markers keep the feeling: "!", "?!", intensifiers, chat items
    assert read("is the horror update scary!").register == "statement"
    assert read("why is this so scary").register == "statement"
    assert read("how did he survive that?!").register == "statement"
    n = read("the sad ending needs all the gems")
    assert n.register == "naming" and n.strength == pytest.approx(calm.naming)
    # a linking verb or a first-person word makes it a judgement or a feeling
    assert read("the toilet level is disgusting").register == "statement"
    assert read("the ending made me cry").register == "statement"
    i = read("kill the healer first")
    assert i.register == "instruction" and i.strength == pytest.approx(calm.instruction)
    assert read("you need to beat the dragon").register == "instruction"
    # "what a ..." is an exclamation, not a question
    assert read("what a delightful surprise party").register == "statement"


def test_a_mostly_capital_line_is_shouted_as_a_whole() -> None:
    shouting = default_rules().shouting
    assert shouting is not None
    quiet = read("this game is rigged happy")
    loud = read("THIS GAME IS RIGGED HAPPY")
    assert loud.strength > quiet.strength * shouting.line_factor * 0.99
    # habitually capitalised chat items alone are not shouting
    assert read("LOL").strength == read("lol").strength


_AFFECT = frozenset({"horror", "dragon", "scary", "disgusting", "sad", "cry", "kill", "furious",
                     "creepy", "afraid", "happy", "pizza", "charity", "weak", "anxiety"})
_FACT_WORDS = {w: w for w in ("dlc", "out", "now", "boss", "fight", "end", "level", "fire",
                              "eating", "pizza", "doing", "charity", "stream", "today", "weak",
                              "anxiety", "back", "basement", "cat", "sleeping", "crazy", "home")}


def read_facts(text: str) -> TextAnalysis:
    lexicon = LEXICON | _FACT_WORDS
    return TextAnalyzer(lexicon.get, affect=_AFFECT.__contains__).analyse(text)


@pytest.mark.parametrize("line", [
    "the horror dlc is out now",  # affect words only in the named thing
    "the boss fight is at the end of the level",
    "the dragon is weak to fire",  # "weak to": game-stat talk, a neutral phrase
    "i am eating pizza",  # an activity: its object is not predicated
    "we are doing a charity stream today",
    "my cat is sleeping",
    "elden ring dlc is out",  # a name is a named thing
])
def test_statements_of_fact_are_calm(line: str) -> None:
    calm = default_rules().calm
    assert calm is not None
    reading = read_facts(line)
    assert reading.register == "fact", line
    assert reading.strength == pytest.approx(calm.fact)


@pytest.mark.parametrize("line", [
    "this is so scary",  # a marker (intensifier)
    "the basement is scary",  # an affect word predicated
    "this game is disgusting",
    "i am sad",
    "my anxiety is back",  # a possessive does not name a thing
    "i hate the dragon",  # hate: an affect word before any predicate, not named
    "the boss is out and i am furious",  # every clause must be a fact
    "that's crazy",  # a bare judgement of the moment: left to the model
])
def test_feelings_and_judgements_are_not_taken_for_facts(line: str) -> None:
    assert read_facts(line).register == "statement", line


def test_the_fact_rule_needs_an_affect_vocabulary() -> None:
    lexicon = LEXICON | _FACT_WORDS
    assert TextAnalyzer(lexicon.get).analyse("the horror dlc is out now").register == "statement"
