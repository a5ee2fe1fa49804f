"""The README and every command's help name what the command line has: each subcommand, and
each timing profile wherever a profile can be chosen."""

import re

import pytest

from conftest import ROOT
from swarmpath.cli import build_parser
from swarmpath.timing.profiles import PROFILES

README = (ROOT / "README.md").read_text(encoding="utf-8")


def subcommands() -> dict:
    parser = build_parser()
    return parser._subparsers._group_actions[0].choices


def profile_option(sub):
    return next((a for a in sub._actions if "--profile" in a.option_strings), None)


def test_the_parser_has_the_commands_the_tests_know():
    # the oracle of the tests below sees the real parser
    assert {"run", "time", "verify", "simulate", "view", "export", "plot"} <= set(subcommands())


@pytest.mark.parametrize("name", sorted(subcommands()))
def test_every_subcommand_has_a_synopsis_in_the_readme(name):
    # a line of a code block that starts with the command, as the README's command lists do
    blocks = "\n".join(re.findall(r"```sh\n(.*?)```", README, flags=re.S))
    assert re.search(rf"^swarmpath {name}\b", blocks, flags=re.M), f"README has no synopsis of `swarmpath {name}`"


@pytest.mark.parametrize("name", sorted(n for n, sub in subcommands().items() if profile_option(sub)))
def test_every_profile_is_explained_where_one_can_be_chosen(name):
    sub = subcommands()[name]
    text = " ".join(sub.format_help().split())
    assert tuple(profile_option(sub).choices) == PROFILES
    for profile in PROFILES:
        assert re.search(rf"\b{profile} \(", text), f"swarmpath {name} --help does not explain {profile}"


def test_the_readme_run_synopsis_lists_every_profile():
    synopsis = README.split("swarmpath run SCENARIO", 1)[1].split("```", 1)[0]
    listed = re.search(r"--profile ([a-z|]+)", synopsis).group(1).split("|")
    assert sorted(listed) == sorted(PROFILES)
