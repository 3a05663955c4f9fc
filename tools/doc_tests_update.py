#!/usr/bin/env python3
"""Rewrites the figures of the marked doc-test examples (docs/doc-tests.md)
after a model change: runs every <!-- doc-test --> block of the given pages as
tests/cli_docs.sh does and replaces each number the page shows by the number
the program prints now, keeping the page's text, its layout and its "..."
elisions. Where the words differ (a changed message or a new output line) it
changes nothing in that block and says where: edit those by hand.

usage: tools/doc_tests_update.py PATH/TO/dynacc [--replace] [FILE.md ...]   (default: README.md docs/*.md)
--replace: where the words differ, replace the block's documented output by
the whole printed output (drops its "..." elisions: read the diff).
Then run tests/cli_docs.sh (ctest -R cli_docs) to check the result.
"""
import os
import re
import subprocess
import sys
import tempfile

PUNCT = set('{}[](),;:"')
NUM = re.compile(r'[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?')


def tokens(lines):
    """Tokens as cli_docs.sh cuts them: (kind, text, line index, start, end)."""
    out = []
    for li, l in enumerate(lines):
        i, n = 0, len(l)
        while i < n:
            c = l[i]
            if c.isspace():
                i += 1
                continue
            prev = l[i - 1] if i > 0 else ' '
            if c in PUNCT:
                out.append(('t', c, li, i, i + 1))
                i += 1
                continue
            m = NUM.match(l, i)
            if not re.match(r'[A-Za-z0-9_.]', prev) and m:
                out.append(('n', m.group(0), li, i, m.end()))
                i = m.end()
                continue
            j = i + 1
            while j < n:
                d = l[j]
                if d.isspace() or d in PUNCT:
                    break
                if not re.match(r'[A-Za-z0-9_.]', l[j - 1]) and NUM.match(l, j):
                    break
                j += 1
            out.append(('t', l[i:j], li, i, j))
            i = j
    return out


def align(pat, txt):
    """Pairs (pattern index, text index) of a match in which any number
    matches any number and words match exactly; '...' matches any run.
    None when there is none."""
    np_, nt = len(pat), len(txt)
    ok = [[False] * (nt + 1) for _ in range(np_ + 1)]
    ok[0][0] = True
    for i in range(1, np_ + 1):
        p = pat[i - 1]
        if p[0] == 't' and p[1] == '...':
            ok[i][0] = ok[i - 1][0]
            for j in range(1, nt + 1):
                ok[i][j] = ok[i - 1][j] or ok[i][j - 1]
        else:
            for j in range(1, nt + 1):
                t = txt[j - 1]
                same = (p[0] == t[0] == 'n') or (p[0] == 't' and t[0] == 't' and p[1] == t[1])
                ok[i][j] = ok[i - 1][j - 1] and same
    if not ok[np_][nt]:
        return None
    pairs, i, j = [], np_, nt
    while i > 0:
        p = pat[i - 1]
        if p[0] == 't' and p[1] == '...':
            if j > 0 and ok[i][j - 1]:
                j -= 1
            else:
                i -= 1
        else:
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
    return pairs


def as_shown(doc, printed):
    """The printed number with as many decimals as the page shows (a page may
    round what the program prints), or as printed."""
    if 'e' in doc.lower() or 'e' in printed.lower():
        return printed
    dec = len(doc.split('.')[1]) if '.' in doc else 0
    pdec = len(printed.split('.')[1]) if '.' in printed else 0
    if dec >= pdec:
        return printed
    v = f'{float(printed):.{dec}f}'
    if doc.startswith('+') and not v.startswith('-'):
        v = '+' + v
    return v


def blocks(lines):
    """Marked blocks: lists of (command, first output line index, output line indices)."""
    k, out = 0, []
    while k < len(lines):
        m = re.match(r'^\s*(```+|~~~+)', lines[k])
        if m:
            fence = m.group(1)
            k += 1
            while k < len(lines) and not re.match(r'^\s*' + re.escape(fence) + r'\s*$', lines[k]):
                k += 1
            k += 1
            continue
        if not re.match(r'^\s*<!--\s*doc-test\s*-->\s*$', lines[k]):
            k += 1
            continue
        f = k + 1
        while f < len(lines) and not lines[f].strip():
            f += 1
        m = re.match(r'^(\s*)(```+|~~~+)', lines[f]) if f < len(lines) else None
        if not m:
            k += 1
            continue
        ind, fence = m.group(1), m.group(2)
        e, cmds = f + 1, []
        while e < len(lines) and not re.match(r'^\s*' + re.escape(fence) + r'\s*$', lines[e]):
            body = lines[e][len(ind):] if lines[e].startswith(ind) else lines[e]
            if body.startswith('$ '):
                cmd = body[2:]
                while cmd.endswith('\\') and e + 1 < len(lines):
                    e += 1
                    cmd += '\n' + lines[e][len(ind):]
                cmds.append([cmd, []])
            elif cmds:
                cmds[-1][1].append(e)
            e += 1
        out.append((k + 1, cmds, len(ind)))
        k = e + 1
    return out


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    binary = os.path.abspath(sys.argv[1])
    replace = '--replace' in sys.argv[2:]
    sys.argv = [a for a in sys.argv if a != '--replace']
    src = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    files = sys.argv[2:] or [os.path.join(src, 'README.md')] + sorted(
        os.path.join(src, 'docs', f) for f in os.listdir(os.path.join(src, 'docs')) if f.endswith('.md'))
    tmp = tempfile.mkdtemp(prefix='doc-tests-')
    os.mkdir(os.path.join(tmp, 'bin'))
    os.symlink(binary, os.path.join(tmp, 'bin', 'dynacc'))
    env = dict(os.environ, PATH=os.path.join(tmp, 'bin') + ':' + os.environ['PATH'])
    manual = 0
    for path in files:
        lines = open(path).read().split('\n')
        wd = os.path.join(tmp, re.sub(r'[^A-Za-z0-9]+', '_', os.path.relpath(path, src)))
        os.mkdir(wd)
        os.symlink(os.path.join(src, 'cases'), os.path.join(wd, 'cases'))
        changed = False
        for mark, cmds, ind in blocks(lines):
            for cmd, outl in cmds:
                run = re.sub(r'(^|[|;&]\s*)(?:\./)?build/dynacc(?=\s|$)', r'\1dynacc', cmd)
                r = subprocess.run(['bash', '-c', run], cwd=wd, env=env, capture_output=True, text=True,
                                   stdin=subprocess.DEVNULL, timeout=600)
                if r.returncode != 0:
                    print(f'{os.path.relpath(path, src)}:{mark}: "{cmd}" exited {r.returncode}: {r.stderr.strip()}')
                    manual += 1
                    break
                if not outl:
                    continue
                doc = [lines[i][ind:] for i in outl]
                pat, txt = tokens(doc), tokens(r.stdout.split('\n'))
                pairs = align(pat, txt)
                if pairs is None and replace:
                    printed = r.stdout.rstrip('\n').split('\n')
                    first, last = outl[0], outl[-1]
                    lines[first:last + 1] = [' ' * ind + l if l else l for l in printed]
                    print(f'{os.path.relpath(path, src)}:{mark}: "{cmd}": output replaced')
                    changed = True
                    break
                if pairs is None:
                    print(f'{os.path.relpath(path, src)}:{mark}: "{cmd}": the words differ, edit by hand')
                    manual += 1
                    break
                edits = {}
                for pi, ti in pairs:
                    p, t = pat[pi], txt[ti]
                    if p[0] == 'n' and p[1] != t[1]:
                        edits.setdefault(p[2], []).append((p[3], p[4], as_shown(p[1], t[1])))
                for li, es in edits.items():
                    line = doc[li]
                    for s, e, new in sorted(es, reverse=True):
                        line = line[:s] + new + line[e:]
                    lines[outl[li]] = lines[outl[li]][:ind] + line
                    changed = True
        if changed:
            open(path, 'w').write('\n'.join(lines))
            print(f'{os.path.relpath(path, src)}: figures updated')
    sys.exit(1 if manual else 0)


if __name__ == '__main__':
    main()
