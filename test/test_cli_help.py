"""Every console script answers --help with its usage and exits; docs/cli.md quotes it."""

from cli_help import block_pattern, console_scripts, help_text, PAGE
import pytest

PROGRAMS = console_scripts()


def test_every_console_script_is_documented():
    assert set(PROGRAMS) == {'eha_autopilot', 'eha_campaign', 'eha_characterize', 'eha_ctl',
                             'eha_demo', 'eha_fdm', 'eha_flight', 'eha_identify', 'eha_live',
                             'eha_managed_node', 'eha_monitor', 'eha_node', 'eha_replay',
                             'eha_scenario', 'eha_sim'}


@pytest.mark.parametrize('program', sorted(PROGRAMS))
def test_the_page_quotes_the_current_help(program):
    text = help_text(PROGRAMS[program])
    assert text.startswith(f'usage: {program} ')
    with open(PAGE, encoding='utf-8') as stream:
        quoted = block_pattern(program).search(stream.read())
    assert quoted is not None, f'docs/cli.md has no "Usage (`{program} --help`):" block'
    assert quoted.group(2) == text, 'docs/cli.md is stale: run make docs'
