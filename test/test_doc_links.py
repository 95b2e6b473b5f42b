"""Every relative link in README.md, docs/ and bench/RESULTS.md resolves: the file exists, and
a ``#anchor`` into a Markdown file names one of its headings (GitHub's rule for heading ids:
lower case, punctuation dropped except ``-`` and ``_``, spaces to ``-``, repeats numbered)."""
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LINK = re.compile(r'!?\[[^\]]*\]\(([^)\s]+)\)')
FENCE = re.compile(r'^\s*(```|~~~)')


def documents(root: Path = ROOT) -> list[Path]:
    return [root / 'README.md', *sorted((root / 'docs').rglob('*.md')), root / 'bench' / 'RESULTS.md']


def prose(text: str) -> list[str]:
    """The lines outside fenced code blocks (a ``# comment`` in a shell block is no heading)."""
    lines, fenced = [], False
    for line in text.splitlines():
        if FENCE.match(line):
            fenced = not fenced
        elif not fenced:
            lines.append(line)
    return lines


def slug(heading: str) -> str:
    text = re.sub(r'[^\w\- ]', '', heading.strip().lower())
    return text.replace(' ', '-')


def anchors(path: Path) -> set[str]:
    seen: dict[str, int] = {}
    out = set()
    for line in prose(path.read_text(encoding='utf-8')):
        match = re.match(r'^#{1,6}\s+(.*?)\s*#*\s*$', line)
        if not match:
            continue
        base = slug(match.group(1))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f'{base}-{n}')
    return out


def broken_links(path: Path) -> list[str]:
    problems = []
    for line in prose(path.read_text(encoding='utf-8')):
        for target in LINK.findall(line):
            if re.match(r'^[a-z][a-z0-9+.-]*:', target):      # http:, https:, mailto:
                continue
            file_part, _, anchor = target.partition('#')
            resolved = (path.parent / file_part).resolve() if file_part else path
            if not resolved.exists():
                problems.append(f'{path.relative_to(ROOT)}: {target}: no such file')
            elif anchor and resolved.suffix == '.md' and anchor not in anchors(resolved):
                problems.append(f'{path.relative_to(ROOT)}: {target}: no heading #{anchor} in {resolved.name}')
    return problems


def test_the_documents_exist_and_link():
    docs = documents()
    assert all(p.is_file() for p in docs), [str(p) for p in docs if not p.is_file()]
    assert sum(len(LINK.findall(p.read_text())) for p in docs) > 20      # the checker sees the links


@pytest.mark.parametrize('path', documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(path):
    assert broken_links(path) == []


def test_the_checker_finds_a_missing_file_and_a_missing_heading(tmp_path, monkeypatch):
    monkeypatch.setattr(__import__(__name__), 'ROOT', tmp_path)
    (tmp_path / 'other.md').write_text('# Other page\n\n## The `cdsm` graph, commands\n\n```sh\n# not a heading\n```\n')
    page = tmp_path / 'page.md'
    page.write_text('[ok](other.md) [ok](other.md#the-cdsm-graph-commands) [ok](#here) [web](https://x.org/a)\n'
                    '# Here\n[bad](missing.md) [bad](other.md#not-a-heading) ![bad](figures/none.png)\n'
                    '```\n[in code](nowhere.md)\n```\n')
    assert broken_links(page) == ['page.md: missing.md: no such file',
                                  'page.md: other.md#not-a-heading: no heading #not-a-heading in other.md',
                                  'page.md: figures/none.png: no such file']


def test_heading_ids_as_github_makes_them():
    assert slug('Managed nodes, live parameters, the `cdsm` graph commands') == \
        'managed-nodes-live-parameters-the-cdsm-graph-commands'
    assert slug('How the PID baseline\'s gains were chosen (`bench/tune_pid.py`)') == \
        'how-the-pid-baselines-gains-were-chosen-benchtune_pidpy'
    assert slug('With an apt-installed ROS 2 Jazzy (colcon)') == 'with-an-apt-installed-ros-2-jazzy-colcon'
