"""The ``--help`` of every console script, as docs/cli.md quotes it.

``python test/cli_help.py --write`` (``make docs``) writes each program's current
``--help`` into the block after its ``Usage (`PROGRAM --help`):`` line of docs/cli.md;
test/test_cli_help.py checks that the page quotes them as they are.
"""

import os
import re
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PAGE = os.path.join(REPO, 'docs', 'cli.md')
# argparse wraps at the terminal's width, read from COLUMNS.
WIDTH = '100'


def console_scripts():
    """Return ``{program: module}`` of setup.py's console scripts."""
    with open(os.path.join(REPO, 'setup.py'), encoding='utf-8') as stream:
        return dict(re.findall(r"'(eha_\w+) = ([\w.]+):main'", stream.read()))


def help_text(module):
    """Return what ``python -m MODULE --help`` prints (the source tree's package)."""
    env = dict(os.environ, COLUMNS=WIDTH,
               PYTHONPATH=os.pathsep.join(p for p in (REPO, os.environ.get('PYTHONPATH')) if p))
    done = subprocess.run([sys.executable, '-m', module, '--help'], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60, check=True)
    return done.stdout.replace(os.path.basename(sys.executable), 'python')


def block_pattern(program):
    """Return the pattern of the quoted help of ``program`` in the page (group 1: the text)."""
    return re.compile(r'(Usage \(`%s --help`\):\n\n```\n)(.*?)(```)' % program, re.S)


def write(page=PAGE):
    """Rewrite every quoted help of ``page`` with the program's current one."""
    with open(page, encoding='utf-8') as stream:
        text = stream.read()
    for program, module in console_scripts().items():
        current = help_text(module)
        text = block_pattern(program).sub(lambda m: m.group(1) + current + m.group(3), text)
    with open(page, 'w', encoding='utf-8') as stream:
        stream.write(text)


if __name__ == '__main__':
    if sys.argv[1:] != ['--write']:
        sys.exit('usage: python test/cli_help.py --write')
    write()
