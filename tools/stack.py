#!/usr/bin/env python3
"""stack.py - worst-case stack depth of functions from GCC's -fcallgraph-info=su output.

Usage: tools/stack.py [-v] DIR FUNC...  (-v: print the deepest chain; DIR holds the objects' .ci files of one target)

Method: every .ci file (one per object, written next to it by -fcallgraph-info=su) lists the
object's functions with their frame size ("N bytes (static)", from -fstack-usage) and its
call edges. All files of a target are merged into one graph (global functions by name,
static ones by file:name), and worst(f) = frame(f) + max over callees of worst(callee).
Callees with no frame anywhere are outside the library (libgcc, libm, libc): they are
counted with an assumed frame (HELPER_BYTES for libgcc's helpers, EXTERN_BYTES for libm/libc
functions) and listed. Recursion is reported and cut; a frame marked "dynamic" (alloca,
VLA) is reported. Indirect calls have no edges: the library has none on its update paths.
"""
import glob
import os
import re
import sys

EXTERN_BYTES = 64      # assumed frame of a libm/libc function
HELPER_BYTES = 16      # assumed frame of a libgcc helper (__aeabi_*, __*di3, __*sf3)

NODE = re.compile(r'node: \{ title: "([^"]+)" label: "([^"]*)"')
EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')
BYTES = re.compile(r'\\n(\d+) bytes \(([a-z ,]+)\)')


def load(d):
    frame, dyn, edges = {}, set(), {}
    for ci in glob.glob(os.path.join(d, '*.ci')):
        with open(ci) as fh:
            for line in fh:
                m = NODE.search(line)
                if m:
                    b = BYTES.search(m.group(2))
                    if b:
                        frame[m.group(1)] = int(b.group(1))
                        if 'dynamic' in b.group(2):
                            dyn.add(m.group(1))
                    continue
                m = EDGE.search(line)
                if m:
                    edges.setdefault(m.group(1), set()).add(m.group(2))
    return frame, dyn, edges


def worst(fn, frame, edges, memo, stack, notes):
    if fn in memo:
        return memo[fn]
    if fn in stack:
        notes.add('recursion at ' + fn)
        return 0
    if fn not in frame:
        notes.add('extern ' + fn)
        return HELPER_BYTES if fn.startswith('__') else EXTERN_BYTES
    stack.add(fn)
    best, via = 0, None
    for c in sorted(edges.get(fn, ())):
        w = worst(c, frame, edges, memo, stack, notes)
        if w > best:
            best, via = w, c
    stack.discard(fn)
    memo[fn] = frame[fn] + best
    PATH[fn] = via
    return memo[fn]


PATH = {}


def path(fn):
    """the deepest call chain below fn, as 'f(frame) > g(frame) > ...'"""
    out, seen = [], set()
    while fn is not None and fn not in seen:
        seen.add(fn)
        out.append(fn.split(':')[-1])
        fn = PATH.get(fn)
    return ' > '.join(out)


def analyse(d, fns):
    frame, dyn, edges = load(d)
    memo, out = {}, {}
    for f in fns:
        notes = set()
        if f not in frame:
            out[f] = (None, {'not found'})
            continue
        w = worst(f, frame, edges, memo, set(), notes)
        if dyn:
            notes |= {'dynamic frame in ' + x for x in dyn}
        out[f] = (w, notes)
    return out


if __name__ == '__main__':
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    verbose = '-v' in sys.argv
    args = [a for a in sys.argv[1:] if a != '-v']
    for f, (w, notes) in analyse(args[0], args[1:]).items():
        ext = sorted(n[7:] for n in notes if n.startswith('extern '))
        other = sorted(n for n in notes if not n.startswith('extern '))
        print('%-28s %6s B%s%s' % (f, '?' if w is None else w,
                                   ('  (+extern: ' + ', '.join(ext) + ')') if ext else '',
                                   ('  ' + '; '.join(other)) if other else ''))
        if verbose:
            print('    deepest: ' + path(f))
