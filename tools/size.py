#!/usr/bin/env python3
"""size.py - footprint of every library module on every cross target (make size).

Usage: tools/size.py --out build/size.tsv --target NAME "CC FLAGS" OBJDIR [--target ...]

Method (per target, per module):
- Modules are the public headers lib/include/openmotion/om_<m>.h (except om.h and
  om_types.h); the name is the filters' CLI name: the stem without "om_", "_q31" -> "-q"
  (om_cgo_q31.h -> cgo-q, om_calib_q31.h -> calib-q). A header whose source is not built
  for a target gives no row there (every module builds for all three now; rv32imac
  freestanding, its probe providing the memcpy/memset the environment would).
- Flash (text = .text + .rodata), data and bss: a probe that references every non-inline
  function the header declares is linked against the target's libopenmotion.a with
  --gc-sections (entry = the probe's reference table); the linker map is then read and only
  the library's own input sections are summed, so a module's flash includes the library code
  it pulls in (om_math for a filter, om_fix for cgo-q) but not the C runtime. What the
  runtime adds (libgcc soft-float and 64-bit helpers, libm, libc) is shown as "rt" in the
  readable table only.
- state_bytes: sizeof(om_<m>) compiled for the target, read back as the size of a const
  array of that length (nm -S); 0 when the module has no state struct.
- stack_bytes: worst-case stack of the module's update functions (om_<m>_update, _predict,
  _correct, _apply; the largest), from -fstack-usage through the call graph
  (tools/stack.py); 0 when it has none.
"""
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import stack  # noqa: E402

HDR_DIR = 'lib/include/openmotion'
SKIP = {'om.h', 'om_types.h'}
UPDATE_SUFFIX = ('_update', '_predict', '_correct', '_apply')


def module_name(stem):
    n = stem[3:]
    if n.endswith('_q31'):
        n = n[:-4] + '-q'
    return n


def declared_functions(text):
    """names of the non-inline functions a header declares"""
    text = re.sub(r'/\*.*?\*/', ' ', text, flags=re.S)
    text = re.sub(r'//[^\n]*', ' ', text)
    kept, skip = [], False
    for l in text.split('\n'):
        if l.strip() == '#ifdef __cplusplus':
            skip = True  # the extern "C" { ... } guards
        elif skip and l.strip().startswith('#endif'):
            skip = False
        elif not skip and not l.lstrip().startswith('#'):
            kept.append(l)
    text = '\n'.join(kept)
    names = []
    depth, stmt = 0, ''
    for ch in text:
        if ch == '{':
            if depth == 0 and re.search(r'\bstatic\b', stmt):
                stmt = 'static-body'
            depth += 1
        elif ch == '}':
            depth -= 1
            if depth == 0 and stmt == 'static-body':
                stmt = ''
        elif ch == ';' and depth == 0:
            s = ' '.join(stmt.split())
            m = re.match(r'^(?!typedef|static|extern "C")[\w\s\*]*?\b(om_\w+)\s*\(', s)
            if m:
                names.append(m.group(1))
            stmt = ''
        elif depth == 0 and stmt != 'static-body':
            stmt += ch
    return names


def state_type(stem, text):
    return stem if re.search(r'\}\s*' + stem + r'\s*;', text) else None


def run(cmd):
    return subprocess.run(cmd, shell=True, capture_output=True, text=True)


def parse_map(path):
    """sum of the library's input sections (text, data, bss) and of everything else's text"""
    om = {'text': 0, 'data': 0, 'bss': 0}
    rt = 0
    with open(path) as fh:
        lines = fh.read().split('\n')
    try:
        start = next(i for i, l in enumerate(lines) if l.startswith('Linker script and memory map'))
    except StopIteration:
        return om, rt
    pend = None
    for l in lines[start:]:
        m = re.match(r'^ (\.\S+|COMMON)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$', l)
        if not m and pend:
            m2 = re.match(r'^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$', l)
            if m2:
                m = (pend, m2.group(2), m2.group(3))
                pend = None
            else:
                pend = None
        elif m:
            m = (m.group(1), m.group(3), m.group(4))
        if not m:
            m1 = re.match(r'^ (\.\S+|COMMON)\s*$', l)
            if m1:
                pend = m1.group(1)
            continue
        sec, size, src = m[0], int(m[1], 16), m[2]
        if size == 0 or 'probe' in os.path.basename(src.split('(')[0]):
            continue
        kind = None
        if sec.startswith(('.text', '.rodata', '.srodata')):
            kind = 'text'
        elif sec.startswith(('.data', '.sdata')):
            kind = 'data'
        elif sec.startswith(('.bss', '.sbss')) or sec == 'COMMON':
            kind = 'bss'
        if kind is None:
            continue
        if 'libopenmotion.a(' in src:
            om[kind] += size
        elif kind == 'text':
            rt += size
    return om, rt


# OM_SIZE_SYMS=cgo,mekf (make size): also list the library symbols each image links, largest
# first, to see where a module's flash goes
SYMS = set(x for x in os.environ.get('OM_SIZE_SYMS', '').split(',') if x)


def print_symbols(target, name, nm, elf):
    rows = []
    for l in run('%s -S --size-sort -r %s' % (nm, elf)).stdout.split('\n'):
        p = l.split()
        if len(p) == 4 and p[2] in 'TtRrDdBb' and p[3] != 'om_size_refs':
            rows.append((int(p[1], 16), p[3]))
    print('%s %s: %d symbols, %d bytes' % (target, name, len(rows), sum(r[0] for r in rows)))
    for sz, sym in rows:
        print('  %6d  %s' % (sz, sym))


def measure(target, cc, objdir, modules, tmp):
    rows = []
    is_rv = 'riscv' in cc
    nm = 'riscv64-unknown-elf-nm' if is_rv else 'arm-none-eabi-nm'
    built = {os.path.splitext(f)[0] for f in os.listdir(objdir) if f.endswith('.o')}
    lib = os.path.join(objdir, 'libopenmotion.a')
    libs = '-lgcc' if is_rv else '-Wl,--start-group -lm -lc -lgcc -Wl,--end-group'
    for stem, name, funcs, st, text in modules:
        if stem not in built or not funcs:
            continue
        probe = os.path.join(tmp, '%s_%s_probe.c' % (target, stem))
        with open(probe, 'w') as fh:
            fh.write('#include "openmotion/%s.h"\n' % stem)
            fh.write('typedef void (*om_size_fn)(void);\n')
            fh.write('const om_size_fn om_size_refs[] = {\n%s};\n' %
                     ''.join('    (om_size_fn)%s,\n' % f for f in funcs))
            if st:
                fh.write('const unsigned char om_size_state[sizeof(%s)] = {0};\n' % st)
            if is_rv:
                # freestanding: the environment provides memcpy/memset (GCC requires them of
                # every freestanding one); the probe stands in, and its sections are not counted
                fh.write('void *memcpy(void *d, const void *s, unsigned n);\n'
                         'void *memset(void *d, int c, unsigned n);\n'
                         'void *memcpy(void *d, const void *s, unsigned n) { char *o = d; const char *i = s; '
                         'while (n--) *o++ = *i++; return d; }\n'
                         'void *memset(void *d, int c, unsigned n) { char *o = d; while (n--) *o++ = (char)c; '
                         'return d; }\n')
        obj = probe[:-2] + '.o'
        elf = probe[:-2] + '.elf'
        mp = probe[:-2] + '.map'
        r = run('%s -Os -Ilib/include -c %s -o %s' % (cc, probe, obj))
        if r.returncode:
            print('size: %s %s: probe does not compile:\n%s' % (target, name, r.stderr), file=sys.stderr)
            continue
        state = 0
        if st:
            for l in run('%s -S %s' % (nm, obj)).stdout.split('\n'):
                p = l.split()
                if len(p) == 4 and p[3] == 'om_size_state':
                    state = int(p[1], 16)
        r = run('%s -nostartfiles -nostdlib -Wl,--gc-sections -Wl,-e,om_size_refs -Wl,-u,om_size_refs '
                '-Wl,-Map=%s %s %s %s -o %s' % (cc, mp, obj, lib, libs, elf))
        if r.returncode:
            print('size: %s %s: minimal image does not link:\n%s' % (target, name, r.stderr), file=sys.stderr)
            continue
        om, rt = parse_map(mp)
        if name in SYMS:
            print_symbols(target, name, nm, elf)
        upd = [f for f in funcs if f.endswith(UPDATE_SUFFIX)]
        stk = 0
        if upd:
            res = stack.analyse(objdir, upd)
            stk = max((w or 0) for w, _ in res.values())
        rows.append((target, name, om['text'], om['data'], om['bss'], state, stk, rt))
    return rows


def main(argv):
    out = None
    targets = []
    i = 0
    while i < len(argv):
        if argv[i] == '--out':
            out = argv[i + 1]
            i += 2
        elif argv[i] == '--target':
            targets.append((argv[i + 1], argv[i + 2], argv[i + 3]))
            i += 4
        else:
            sys.exit(__doc__)
    modules = []
    for h in sorted(os.listdir(HDR_DIR)):
        if not h.endswith('.h') or h in SKIP:
            continue
        stem = h[:-2]
        with open(os.path.join(HDR_DIR, h)) as fh:
            text = fh.read()
        modules.append((stem, module_name(stem), declared_functions(text), state_type(stem, text), text))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for t, cc, d in targets:
            rows += measure(t, cc, d, modules, tmp)
    hdr = ['target', 'module', 'text', 'data', 'bss', 'state_bytes', 'stack_bytes']
    if out:
        os.makedirs(os.path.dirname(out) or '.', exist_ok=True)
        with open(out, 'w') as fh:
            fh.write('\t'.join(hdr) + '\n')
            for r in rows:
                fh.write('\t'.join(str(x) for x in r[:7]) + '\n')
    print('%-14s %-12s %7s %6s %6s %7s %7s %9s' % ('target', 'module', 'flash', 'data', 'bss', 'state', 'stack', '(+rt)'))
    for r in rows:
        print('%-14s %-12s %7d %6d %6d %7s %7s %9d' % (r[0], r[1], r[2], r[3], r[4], r[5] or '-', r[6] or '-', r[7]))
    print('flash = .text+.rodata of the library code a minimal --gc-sections image of the module '
          'pulls in (bytes); state = sizeof(state struct); stack = worst-case stack of its update '
          'function through the call graph; (+rt) = libgcc/libm/libc text it also needs.')
    if out:
        print('written: ' + out)


if __name__ == '__main__':
    main(sys.argv[1:])
