#!/usr/bin/env python3
"""Run behaviour trees in BehaviorTree.CPP v4 (PyPI `behaviortreepy`) and report what happened.

Conformance oracle for tendon: the same cases are run through tendon's engine and the
two traces are compared.  Only the standard library and `behaviortreepy` are used
(tested with behaviortreepy 0.1.4 = BehaviorTree.CPP 4.8.2, Python 3.11).

    python3 btcpp_runner.py < cases.json > results.json
    python3 btcpp_runner.py --selftest          # built-in trees, printed readably, checked
    options: --timeout SECONDS (per case, default 5), --no-fork (debugging only)

PROTOCOL
--------
stdin, one JSON document:

    {"timeout_s": 5,                                   # optional, per-case wall-clock limit
     "cases": [
      {"name": "seq_basic",
       "xml": "<root BTCPP_format=\"4\" main_tree_to_execute=\"Main\">...</root>",
       "scripts": {"a": ["RUNNING", "SUCCESS"]},       # optional, see "Scripted leaves"
       "blackboard": {"ok": {"type": "bool", "value": true},   # types: int double bool string
                      "n": {"type": "int", "value": 3}},
       "timeout_s": 5,                                 # optional, overrides the global one
       "steps": [{"tick": true},
                 {"set": {"ok": {"type": "bool", "value": false}}},
                 {"unset": ["n"]},                     # extension: Blackboard.unset
                 {"get": {"n": "int"}},                # extension: read values back
                 {"sleep_ms": 30},                     # extension: let timer threads act
                 {"halt": true}]}]}

stdout, one JSON document:

    {"btcpp_version": "4.8.2", "behaviortreepy_version": "0.1.4",
     "cases": [
      {"name": "seq_basic",
       "nodes": [{"uid": 1, "id": "Sequence", "name": "Sequence", "path": "Sequence::1"}, ...],
       "steps": [
         {"kind": "tick", "root": "RUNNING", "calls": ["a:S", "b:R"],
          "transitions": [[2, "IDLE", "RUNNING"], ...], "statuses": ["RUNNING", ...]},
         {"kind": "set"},  {"kind": "unset"},
         {"kind": "sleep", "calls": [...], "transitions": [...], "statuses": [...]},
         {"kind": "halt", "root": "IDLE", "calls": ["b:halt"], "transitions": [...],
          "statuses": [...]}],
       "error": null,                # or a message; the steps up to the error are kept
       "elapsed_ms": 4.1}]}

* nodes: every node with a _uid in the FileLogger2 header XML, sorted by uid (= depth-first
  pre-order, subtrees expanded in place).  id is the registration ID (the XML tag); a
  SubTree node has id "SubTree", "subtree": <its tree ID> and name = its name attribute or,
  when it has none, the tree ID (that is what BT.CPP's node.name() returns).  "path" is
  BT.CPP's full path (SubTree nodes: their _fullpath; others: <parent path>/<name>::<uid>).
* transitions: [uid, previous, new] for every status change during the step, in order.
  statuses: every node's status after the step, in "nodes" order, obtained by applying all
  transitions so far to an all-IDLE start.  Statuses: IDLE RUNNING SUCCESS FAILURE SKIPPED.
* root: what tick_exactly_once() returned (halt: the root's status afterwards).
* calls: the Scripted leaves' callbacks during the step, in order: "a:R"/"a:S"/"a:F"
  (ticked, returned that), "a:halt" (on_halted: halted while RUNNING).  BT.CPP does not
  call anything when it resets a leaf that already finished, so there is no "reset" entry.
* error: bad input (unknown step, bad blackboard spec, a <Scripted> whose name has no
  script, conflicting scripts), the tree failed to build ("nodes" is then []), a
  tick/halt/set raised (the failing step is kept with an "error" field; later steps are not
  run), a Python callback raised, the loggers disagreed, or the case hit its time limit
  (SIGKILLed; the steps finished before are kept) or the worker crashed.
* set/unset steps get calls/transitions/statuses only if something happened meanwhile
  (a timer thread); sleep steps always get them.

Scripted leaves
---------------
One stateful action type `Scripted` is registered.  Its script may be given either as an
attribute, <Scripted name="a" results="RUNNING;SUCCESS"/>, or in the case's "scripts"
table keyed by the name attribute; both may be used (they must agree for a name).  BT.CPP
rejects undeclared attributes ("a port with name [results] is found in the XML ... but not
in the providedPorts()") and the binding cannot declare ports for Python nodes, so the
runner moves every `results` attribute of a <Scripted ...> tag into the side table and
removes it from the XML text (a regex edit of the start tag only; everything else, line
numbers included, is passed to BT.CPP untouched).  Semantics (as tendon's Scripted leaf):
each run from IDLE plays the results from the start, one per tick, repeating the last;
on_start returns results[0], each on_running the next; after SUCCESS/FAILURE or a halt the
next run starts again at results[0].  The position is kept per node (uid), so two leaves
with the same name share a script but not a position.

Why two loggers
---------------
The binding exposes only the root node: no children, no visitor, no status callback into
Python.  BT.CPP's loggers are the only view of the other nodes.
* FileLogger (BT::FileLogger2, .btlog) carries UIDs: the header has the tree XML with _uid
  on every node (and the subtrees); then 9-byte records (6-byte µs timestamp, 2-byte uid,
  1-byte status).  But it is written by a background thread that wakes per transition
  batch (and every 10 ms) and flushes after each batch.  Its flush() must NOT be called:
  in 4.8.2 it flushes the ofstream without the writer's lock, and the race writes buffered
  records twice (seen in testing).  Deleting the logger drains the queue but takes 10 ms
  (the writer's wait predicate ignores the stop flag), so that is no way to sync either.
* StdCoutLogger prints "[t]: <name padded to 25> <prev> -> <new>" synchronously on the
  thread that changes the status (printf + std::endl, flushed per line).  It has names,
  not UIDs.
The worker points its fd 1 at a file; after each step the runner counts the complete new
lines, then polls the .btlog until it holds that many new records, and takes exactly
those.  Each record is checked against its line (name of the uid, previous status in our
table, new status), and the root's status against root_node().status(): any disagreement
is reported as an error.  The header is read with the first records (at most 10 ms wait
when the first step changes nothing).

Isolation and robustness
------------------------
Each case runs in a forked worker (fresh factory, tree, loggers, scripts, fds); the worker
streams one JSON line per finished step to the parent through a pipe, so after a hang or
crash the parent still reports the steps done.  Past the time limit the parent SIGKILLs
the worker.  A hang cannot be interrupted in-process: tick_exactly_once() holds the GIL.

Quirks of BT.CPP / the binding (4.8.2 / 0.1.4)
----------------------------------------------
* Python exceptions in callbacks are printed to stderr and turned into FAILURE by the
  binding; the runner catches them itself and reports an error instead.
* tick_exactly_once() does not release the GIL.  A Timeout (or any node halting from its
  timer thread) over a Python leaf can deadlock: the timer thread takes the Timeout's mutex
  and waits for the GIL to call on_halted, the main thread holds the GIL and waits for the
  mutex.  Use a {"sleep_ms": N} step between ticks to let the timer act; a deadlock shows
  up as a time-limit error.  Transitions made by timer threads are attributed to the step
  during which they are observed.
* RetryUntilSuccessful / Repeat: after a child completion that calls for another attempt,
  they return RUNNING (and emit a wake-up) if the child was IDLE before that attempt, i.e.
  a synchronous child gets one attempt per tick_exactly_once(); a child that was RUNNING
  is re-ticked at once in the same tick (Repeat over "RUNNING;SUCCESS": "a:S", "a:R").
  So Repeat num_cycles=-1 over AlwaysSuccess does not hang.
* A finished root is reset to IDLE inside the tick (transitions R>S then S>I), and
  controls reset their children before their own final transition.  Switch2 sets itself
  RUNNING only after its child's first transition; IfThenElse/WhileDoElse leave the
  condition at its status while a branch runs; Parallel leaves finished children at
  SUCCESS/FAILURE until it completes.
* Scripted leaves named alike share a script; a leaf without a name is named "Scripted".
* The FileLogger must be destroyed before the tree (the binding has no keep-alive).
"""

import json
import os
import re
import select
import signal
import struct
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from xml.sax.saxutils import unescape

STATUSES = ("IDLE", "RUNNING", "SUCCESS", "FAILURE", "SKIPPED")  # BT::NodeStatus values 0..4
SCRIPT_STATUSES = ("RUNNING", "SUCCESS", "FAILURE")
ABBREV = {"RUNNING": "R", "SUCCESS": "S", "FAILURE": "F"}
DEFAULT_TIMEOUT_S = 5.0
LOG_SYNC_TIMEOUT_S = 2.0

_bt = None  # behaviortreepy, imported lazily so --help works without it


def bt():
    global _bt
    if _bt is None:
        import behaviortreepy
        _bt = behaviortreepy
    return _bt


def versions():
    b = bt()
    btcpp = None
    try:  # the binding has no accessor; BT.CPP's version string is in the extension module
        so = os.path.join(os.path.dirname(b.__file__),
                          [f for f in os.listdir(os.path.dirname(b.__file__))
                           if f.startswith("_behaviortreepy") and f.endswith(".so")][0])
        with open(so, "rb") as fh:
            found = set(re.findall(rb"\x00(4\.\d+\.\d+)\x00", fh.read()))
        if len(found) == 1:
            btcpp = found.pop().decode()
    except (OSError, IndexError):
        pass
    return btcpp, getattr(b, "__version__", None)


# ------------------------------------------------------------------ case preparation
class CaseError(Exception):
    pass


_SCRIPTED_TAG = re.compile(r"<Scripted(?=[\s/>])[^>]*>")
_ATTR = r"""(\s){}\s*=\s*("[^"]*"|'[^']*')"""


def parse_results(value, where):
    if isinstance(value, str):
        items = [s.strip() for s in value.split(";") if s.strip()]
    elif isinstance(value, list):
        items = value
    else:
        raise CaseError(f"{where}: results must be a string or a list")
    if not items:
        raise CaseError(f"{where}: empty script")
    for s in items:
        if s not in SCRIPT_STATUSES:
            raise CaseError(f"{where}: bad status {s!r} (allowed: {', '.join(SCRIPT_STATUSES)})")
    return list(items)


def extract_scripts(xml, scripts):
    """Move results="..." of <Scripted> tags into `scripts` (name -> list); return new xml."""
    scripts = {k: parse_results(v, f"scripts[{k!r}]") for k, v in (scripts or {}).items()}

    def fix(m):
        tag = m.group(0)
        rm = re.search(_ATTR.format("results"), tag)
        if not rm:
            return tag
        nm = re.search(_ATTR.format("name"), tag)
        name = unescape(nm.group(2)[1:-1], {"&quot;": '"', "&apos;": "'"}) if nm else "Scripted"
        res = parse_results(unescape(rm.group(2)[1:-1]), f"Scripted {name!r}")
        if name in scripts and scripts[name] != res:
            raise CaseError(f"Scripted {name!r}: conflicting scripts {scripts[name]} and {res}")
        scripts[name] = res
        return tag[:rm.start()] + tag[rm.end():]

    return _SCRIPTED_TAG.sub(fix, xml), scripts


def scripted_names(xml):
    """Names of the <Scripted> leaves in the XML text (None for one without a name)."""
    out = []
    for m in _SCRIPTED_TAG.finditer(xml):
        nm = re.search(_ATTR.format("name"), m.group(0))
        # BT.CPP names a node without a name attribute after its ID
        out.append(unescape(nm.group(2)[1:-1], {"&quot;": '"', "&apos;": "'"}) if nm else "Scripted")
    return out


def set_bb(bb, key, spec):
    if not isinstance(spec, dict) or "type" not in spec or "value" not in spec:
        raise CaseError(f"blackboard entry {key!r}: expected {{\"type\": ..., \"value\": ...}}")
    t, v = spec["type"], spec["value"]
    if t == "int" and isinstance(v, int) and not isinstance(v, bool):
        bb.set_int(key, v)
    elif t == "double" and isinstance(v, (int, float)) and not isinstance(v, bool):
        bb.set_double(key, float(v))
    elif t == "bool" and isinstance(v, bool):
        bb.set_bool(key, v)
    elif t == "string" and isinstance(v, str):
        bb.set_string(key, v)
    else:
        raise CaseError(f"blackboard entry {key!r}: bad type/value {t!r}/{v!r}")


# ------------------------------------------------------------------ Scripted leaves
class Scripts:
    def __init__(self, table):
        self.table = table
        self.pos = {}       # uid -> index of the next result
        self.calls = []
        self.errors = []

    def _play(self, node, start):
        NS = bt().NodeStatus
        try:
            name = node.name()
            res = self.table.get(name)
            if res is None:
                raise CaseError(f"no script for Scripted leaf {name!r}")
            uid = node.uid()
            i = 0 if start else self.pos.get(uid, 0)
            s = res[min(i, len(res) - 1)]
            self.pos[uid] = i + 1
            self.calls.append(f"{name}:{ABBREV[s]}")
            return getattr(NS, s)
        except BaseException as e:  # the binding would swallow it: record it ourselves
            self.errors.append(f"Scripted callback raised: {type(e).__name__}: {e}")
            return NS.FAILURE

    def on_start(self, node):
        return self._play(node, True)

    def on_running(self, node):
        return self._play(node, False)

    def on_halted(self, node):
        try:
            self.calls.append(f"{node.name()}:halt")
            self.pos.pop(node.uid(), None)
        except BaseException as e:
            self.errors.append(f"Scripted on_halted raised: {type(e).__name__}: {e}")


class StderrTap:
    """fd 2 -> a file; new text is passed on to the real stderr and scanned for the
    binding's "Python exception in ..." reports (a safety net behind Scripts' own try)."""

    def __init__(self, path):
        self.real = os.dup(2)
        self.fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o600)
        self.off = 0
        sys.stderr.flush()
        os.dup2(self.fd, 2)

    def poll(self):
        data = b""
        while True:
            c = os.pread(self.fd, 1 << 20, self.off)
            if not c:
                break
            data += c
            self.off += len(c)
        if data:
            os.write(self.real, data)
        text = data.decode(errors="replace")
        return [ln for ln in text.splitlines() if ln.startswith("Python exception in")]

    def close(self):
        sys.stderr.flush()
        self.poll()
        os.dup2(self.real, 2)
        os.close(self.real)
        os.close(self.fd)


# ------------------------------------------------------------------ logger reading
def parse_header(data):
    """-> (body offset, nodes) or None if the header is incomplete."""
    if len(data) < 23:
        return None
    if not data.startswith(b"BTCPP4-FileLogger2"):
        raise CaseError(f"unexpected .btlog header {data[:20]!r}")
    n = struct.unpack_from("<i", data, 19)[0]
    body = 23 + n + 8
    if len(data) < body:
        return None
    root = ET.fromstring(data[23:23 + n].decode())
    nodes = {}

    def walk(el, parent_path):
        for ch in el:
            if "_uid" not in ch.attrib:
                walk(ch, parent_path)
                continue
            uid = int(ch.get("_uid"))
            if ch.tag == "SubTree":
                name = ch.get("name") or ch.get("ID")
                path = ch.get("_fullpath", "")
                info = {"uid": uid, "id": "SubTree", "name": name, "subtree": ch.get("ID"),
                        "path": path}
            else:
                name = ch.get("name", ch.tag)
                path = f"{parent_path}/{name}::{uid}" if parent_path else f"{name}::{uid}"
                info = {"uid": uid, "id": ch.tag, "name": name, "path": path}
            nodes[uid] = info
            walk(ch, path)

    for tree_el in root.findall("BehaviorTree"):
        walk(tree_el, tree_el.get("_fullpath", ""))
    return body, [nodes[u] for u in sorted(nodes)]


_LINE = re.compile(r"^\[[^\]]*\]: (.*) (\S+) -> (\S+)$")
_ANSI = re.compile(r"\x1b\[[0-9;]*m")


class Recorder:
    """FileLogger2 + StdCoutLogger on a tree; fd 1 must already point at `cout_path`."""

    def __init__(self, tree, btlog_path, cout_fd):
        b = bt()
        self.cout_fd, self.cout_off, self.cout_rest = cout_fd, os.lseek(cout_fd, 0, os.SEEK_END), b""
        self.flog = b.FileLogger(tree, btlog_path)
        self.clog = b.StdCoutLogger(tree)
        # Never call self.flog.flush(): in 4.8.2 it flushes the ofstream without the writer
        # thread's lock, and a concurrent flush can write the buffer twice (seen: duplicated
        # records).  The writer flushes after every batch and every 10 ms by itself.
        self.bfd = os.open(btlog_path, os.O_RDONLY)
        self.off = self.nodes = None

    def header(self):
        """Wait for the .btlog header (it reaches the file with the first batch of records,
        or within 10 ms); set self.nodes.  Returns the nodes."""
        if self.nodes is None:
            deadline = time.monotonic() + LOG_SYNC_TIMEOUT_S
            while True:
                hdr = parse_header(os.pread(self.bfd, 1 << 24, 0))
                if hdr:
                    break
                if time.monotonic() > deadline:
                    raise CaseError(".btlog header was not written")
                time.sleep(0.0002)
            self.off, self.nodes = hdr
            self.index = {n["uid"]: i for i, n in enumerate(self.nodes)}
            self.status = ["IDLE"] * len(self.nodes)
        return self.nodes

    def close(self):
        # loggers before the tree; drop the FileLogger first (joins its thread)
        self.clog = None
        self.flog = None
        os.close(self.bfd)

    def _new_lines(self):
        chunk = b""
        while True:
            c = os.pread(self.cout_fd, 1 << 20, self.cout_off)
            if not c:
                break
            chunk += c
            self.cout_off += len(c)
        data = self.cout_rest + chunk
        cut = data.rfind(b"\n") + 1
        self.cout_rest = data[cut:]
        out = []
        for raw in data[:cut].decode(errors="replace").splitlines():
            m = _LINE.match(_ANSI.sub("", raw))
            if m:
                out.append((m.group(1).rstrip(" "), m.group(2), m.group(3)))
            elif raw.strip():
                out.append(None)  # something else printed on stdout: ignored but noted
        return [x for x in out if x is not None]

    def collect(self):
        """Transitions since the last call: [[uid, prev, new], ...]."""
        lines = self._new_lines()
        self.header()
        need = 9 * len(lines)
        data = b""
        deadline = time.monotonic() + LOG_SYNC_TIMEOUT_S
        while True:
            data = os.pread(self.bfd, need, self.off) if need else b""
            if len(data) >= need:
                break
            if time.monotonic() > deadline:
                raise CaseError(f"FileLogger fell behind: {len(data) // 9} of {len(lines)} records")
            time.sleep(0.0002)
        self.off += need
        trans = []
        for k, (name, prev, new) in enumerate(lines):
            rec = data[9 * k:9 * k + 9]
            uid = int.from_bytes(rec[6:8], "little")
            st = STATUSES[rec[8]] if rec[8] < len(STATUSES) else f"?{rec[8]}"
            i = self.index.get(uid)
            if i is None:
                raise CaseError(f"transition of unknown uid {uid}")
            node = self.nodes[i]
            # FileLogger2's header leaves out a SubTree's name attribute (the stdout logger
            # has it): a SubTree's name is not compared.
            named = node["id"] == "SubTree" or node["name"] == name
            if not named or st != new or self.status[i] != prev:
                raise CaseError(
                    f"loggers disagree: btlog uid {uid} ({node['name']}) {self.status[i]} -> {st}"
                    f" vs stdout {name} {prev} -> {new}")
            trans.append([uid, prev, st])
            self.status[i] = st
        return trans


# ------------------------------------------------------------------ one case (worker side)
def run_case(case, workdir, emit, cleanup=True):
    """Run one case; emit(dict) is called with {"nodes"}, each {"step"}, finally {"error"}.

    cleanup=False (forked worker, which then _exits) skips destroying the loggers and the
    tree: FileLogger2's destructor can wait up to 10 ms for its writer thread."""
    b = bt()
    NS_NAME = {getattr(b.NodeStatus, s): s for s in STATUSES}
    xml, table = extract_scripts(case["xml"], case.get("scripts"))
    missing = sorted(set(scripted_names(xml)) - set(table))
    if missing:
        raise CaseError(f"no script for Scripted leaf {', '.join(map(repr, missing))}")
    scripts = Scripts(table)
    factory = b.BehaviorTreeFactory()
    factory.register_simple_stateful_action("Scripted", scripts.on_start, scripts.on_running,
                                            scripts.on_halted)
    bb = b.Blackboard.create()
    for k, spec in (case.get("blackboard") or {}).items():
        set_bb(bb, k, spec)

    cout_path = os.path.join(workdir, "cout.txt")
    cout_fd = os.open(cout_path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o600)
    os.dup2(cout_fd, 1)
    tap = StderrTap(os.path.join(workdir, "cerr.txt"))
    try:
        _build_and_run(case, xml, bb, factory, scripts, workdir, cout_fd, tap, emit, cleanup,
                       NS_NAME)
    finally:
        tap.close()


def _build_and_run(case, xml, bb, factory, scripts, workdir, cout_fd, tap, emit, cleanup,
                   NS_NAME):
    try:
        tree = factory.create_tree_from_text(xml, bb)
    except Exception as e:
        raise CaseError(f"build failed: {e}")
    if not cleanup:
        _keep.append(tree)  # never destroyed: the worker leaves with os._exit
    rec = Recorder(tree, os.path.join(workdir, "t.btlog"), cout_fd)
    if not cleanup:
        _keep.append(rec)
    try:
        _run_steps(case, tree, rec, scripts, emit, NS_NAME, tap)
    finally:
        if cleanup:  # loggers before the tree
            rec.close()
            del rec
            del tree


def _run_steps(case, tree, rec, scripts, emit, NS_NAME, tap):
    root_node = tree.root_node()
    emitted = False
    for i, step in enumerate(case.get("steps") or []):
        if not isinstance(step, dict):
            raise CaseError(f"step {i}: expected an object, got {step!r}")
        ncalls = len(scripts.calls)
        out, err = {"kind": "?"}, None
        try:
            if step.get("tick"):
                out["kind"] = "tick"
                out["root"] = NS_NAME.get(tree.tick_exactly_once())
            elif step.get("halt"):
                out["kind"] = "halt"
                tree.halt_tree()
                out["root"] = NS_NAME.get(root_node.status())
            elif "set" in step:
                out["kind"] = "set"
                rbb = tree.root_blackboard()
                for k, spec in step["set"].items():
                    set_bb(rbb, k, spec)
            elif "unset" in step:
                out["kind"] = "unset"
                rbb = tree.root_blackboard()
                for k in step["unset"]:
                    rbb.unset(k)
            elif "get" in step:
                # extension: read root blackboard values, {"get": {"key": "int"}}
                out["kind"] = "get"
                rbb = tree.root_blackboard()
                getters = {"int": rbb.get_int, "double": rbb.get_double,
                           "bool": rbb.get_bool, "string": rbb.get_string}
                values = {}
                for k, t in step["get"].items():
                    if t not in getters:
                        raise CaseError(f"step {i}: cannot get type {t!r}")
                    values[k] = getters[t](k)
                out["values"] = values
            elif "sleep_ms" in step:
                out["kind"] = "sleep"
                time.sleep(float(step["sleep_ms"]) / 1000.0)
            else:
                raise CaseError(f"step {i}: unknown step {step!r}")
        except CaseError:
            raise
        except Exception as e:
            err = f"step {i} ({out['kind']}) raised {type(e).__name__}: {e}"
            if out["kind"] in ("tick", "halt"):
                out.setdefault("root", None)
        py_exc = tap.poll()
        if scripts.errors or py_exc:
            err = err or f"step {i}: " + "; ".join(scripts.errors or py_exc)
        trans = rec.collect()
        if not emitted:
            emit({"nodes": rec.nodes})
            emitted = True
        if not err and NS_NAME.get(root_node.status()) != rec.status[0]:
            raise CaseError(f"step {i}: root is {NS_NAME.get(root_node.status())} but the "
                            f"logged transitions say {rec.status[0]}")
        if out["kind"] not in ("set", "unset", "get") or trans or len(scripts.calls) > ncalls:
            out["calls"] = scripts.calls[ncalls:]
            out["transitions"] = trans
            out["statuses"] = list(rec.status)
        if err:
            out["error"] = err
        emit({"step": out})
        if err:
            emit({"error": err})
            break
    if not emitted:  # no steps
        emit({"nodes": rec.header()})


# ------------------------------------------------------------------ isolation (parent side)
_keep = []


def run_isolated(case, workroot, timeout_s, fork=True):
    t0 = time.perf_counter()
    result = {"name": case.get("name"), "nodes": [], "steps": [], "error": None}
    workdir = tempfile.mkdtemp(dir=workroot)

    def absorb(msg):
        if "nodes" in msg:
            result["nodes"] = msg["nodes"]
        elif "step" in msg:
            result["steps"].append(msg["step"])
        elif "error" in msg:
            result["error"] = result["error"] or msg["error"]

    def guarded(emit, cleanup=True):
        try:
            if not isinstance(case, dict) or not isinstance(case.get("xml"), str):
                raise CaseError("a case needs an \"xml\" string")
            run_case(case, workdir, emit, cleanup)
        except CaseError as e:
            emit({"error": str(e)})
        except Exception as e:
            emit({"error": f"{type(e).__name__}: {e}"})

    if not fork:
        saved = os.dup(1)
        try:
            guarded(absorb)
        finally:
            os.dup2(saved, 1)
            os.close(saved)
    else:
        sys.stdout.flush()
        sys.stderr.flush()
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:  # worker
            code = 0
            try:
                os.close(r)
                wf = os.fdopen(w, "w", buffering=1)

                def emit(msg):
                    wf.write(json.dumps(msg) + "\n")
                    wf.flush()
                guarded(emit, cleanup=False)
                wf.write('{"done": true}\n')
                wf.flush()
            except BaseException:
                code = 1
            os._exit(code)
        os.close(w)
        buf, done = b"", False
        deadline = time.monotonic() + timeout_s
        with os.fdopen(r, "rb", buffering=0) as rf:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    break
                ready, _, _ = select.select([rf], [], [], left)
                if not ready:
                    continue
                chunk = rf.read(65536)
                if not chunk:
                    break
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for ln in lines:
                    msg = json.loads(ln)
                    if msg.get("done"):
                        done = True
                    else:
                        absorb(msg)
        if not done:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        _, st = os.waitpid(pid, 0)
        if not done:
            if time.monotonic() >= deadline:
                why = (f"time limit {timeout_s:g} s exceeded (hang or deadlock) after "
                       f"{len(result['steps'])} steps")
                if "<Timeout" in str(case.get("xml")):
                    why += "; a Timeout over a Python leaf can deadlock (see the runner's docstring)"
            elif os.WIFSIGNALED(st):
                why = f"worker killed by signal {os.WTERMSIG(st)} after {len(result['steps'])} steps"
            else:
                why = f"worker exited early (status {st}) after {len(result['steps'])} steps"
            result["error"] = result["error"] or why
    for f in os.listdir(workdir):
        os.unlink(os.path.join(workdir, f))
    os.rmdir(workdir)
    result["elapsed_ms"] = round((time.perf_counter() - t0) * 1000, 2)
    return result


def run_all(doc, timeout_s=None, fork=True):
    btcpp, pyver = versions()
    cases = doc.get("cases", []) if isinstance(doc, dict) else []
    gtimeout = float(timeout_s or doc.get("timeout_s") or DEFAULT_TIMEOUT_S)
    shm = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
    workroot = tempfile.mkdtemp(prefix="btcpp_runner.", dir=shm)
    try:
        out = [run_isolated(c, workroot, float(c.get("timeout_s", gtimeout))
                            if isinstance(c, dict) else gtimeout, fork) for c in cases]
    finally:
        try:
            os.rmdir(workroot)
        except OSError:
            pass
    return {"btcpp_version": btcpp, "behaviortreepy_version": pyver, "cases": out}


# ------------------------------------------------------------------ self-test
def _tree(body, extra=""):
    return ('<root BTCPP_format="4" main_tree_to_execute="Main"><BehaviorTree ID="Main">'
            + body + "</BehaviorTree>" + extra + "</root>")


T, H = {"tick": True}, {"halt": True}


def _set(**kv):
    def spec(v):
        if isinstance(v, bool):
            return {"type": "bool", "value": v}
        if isinstance(v, int):
            return {"type": "int", "value": v}
        if isinstance(v, float):
            return {"type": "double", "value": v}
        return {"type": "string", "value": v}
    return {k: spec(v) for k, v in kv.items()}


# (case, expected [(root, calls)] per tick/halt step, expected error substring or None)
SELFTEST = [
    ({"name": "sequence",
      "xml": _tree('<Sequence><Scripted name="a" results="SUCCESS"/>'
                   '<Scripted name="b" results="RUNNING;SUCCESS"/>'
                   '<Scripted name="c" results="FAILURE"/></Sequence>'),
      "steps": [T, T, T, H]},
     [("RUNNING", ["a:S", "b:R"]), ("FAILURE", ["b:S", "c:F"]), ("RUNNING", ["a:S", "b:R"]),
      ("IDLE", ["b:halt"])], None),
    ({"name": "fallback",
      "xml": _tree('<Fallback><Scripted name="a"/><Scripted name="b"/><Scripted name="c"/></Fallback>'),
      "scripts": {"a": ["FAILURE"], "b": ["RUNNING", "FAILURE"], "c": ["SUCCESS"]},
      "steps": [T, T, T]},
     [("RUNNING", ["a:F", "b:R"]), ("SUCCESS", ["b:F", "c:S"]), ("RUNNING", ["a:F", "b:R"])], None),
    ({"name": "reactive_sequence_preemption",
      "xml": _tree('<ReactiveSequence><ScriptCondition code="ok"/>'
                   '<Scripted name="a" results="RUNNING"/></ReactiveSequence>'),
      "blackboard": _set(ok=True),
      "steps": [T, T, {"set": _set(ok=False)}, T, {"set": _set(ok=True)}, T]},
     [("RUNNING", ["a:R"]), ("RUNNING", ["a:R"]), ("FAILURE", ["a:halt"]), ("RUNNING", ["a:R"])],
     None),
    ({"name": "parallel_success_count_2",
      "xml": _tree('<Parallel success_count="2" failure_count="2">'
                   '<Scripted name="a" results="RUNNING;SUCCESS"/>'
                   '<Scripted name="b" results="RUNNING;RUNNING;SUCCESS"/>'
                   '<Scripted name="c" results="RUNNING"/></Parallel>'),
      "steps": [T, T, T]},
     [("RUNNING", ["a:R", "b:R", "c:R"]), ("RUNNING", ["a:S", "b:R", "c:R"]),
      ("SUCCESS", ["b:S", "c:halt"])], None),
    ({"name": "retry_3_over_FFS",
      "xml": _tree('<RetryUntilSuccessful num_attempts="3">'
                   '<Scripted name="a" results="FAILURE;FAILURE;SUCCESS"/></RetryUntilSuccessful>'),
      "steps": [T, T, T]},
     # each run restarts the script, so a always fails; one attempt per tick (the child was
     # IDLE before each attempt, so Retry yields RUNNING between attempts)
     [("RUNNING", ["a:F"]), ("RUNNING", ["a:F"]), ("FAILURE", ["a:F"])], None),
    ({"name": "retry_3_blackboard_counter",
      "xml": _tree('<RetryUntilSuccessful num_attempts="3"><Sequence><Script code="n := n + 1"/>'
                   '<ScriptCondition code="n >= 3"/></Sequence></RetryUntilSuccessful>'),
      "blackboard": _set(n=0),
      "steps": [T, T, T]},
     [("RUNNING", []), ("RUNNING", []), ("SUCCESS", [])], None),
    ({"name": "repeat_3",
      "xml": _tree('<Repeat num_cycles="3"><Scripted name="a" results="RUNNING;SUCCESS"/></Repeat>'),
      "steps": [T] * 6},
     # an async child (RUNNING before it succeeded) is re-ticked within the same tick
     [("RUNNING", ["a:R"]), ("RUNNING", ["a:S", "a:R"]), ("RUNNING", ["a:S", "a:R"]),
      ("SUCCESS", ["a:S"]), ("RUNNING", ["a:R"]), ("RUNNING", ["a:S", "a:R"])], None),
    ({"name": "switch2",
      "xml": _tree('<Switch2 variable="{sw}" case_1="1" case_2="foo">'
                   '<Scripted name="k1" results="RUNNING"/><Scripted name="k2" results="SUCCESS"/>'
                   '<Scripted name="kd" results="FAILURE"/></Switch2>'),
      "blackboard": _set(sw="1"),
      "steps": [T, {"set": _set(sw="foo")}, T, {"set": _set(sw="zzz")}, T]},
     [("RUNNING", ["k1:R"]), ("SUCCESS", ["k1:halt", "k2:S"]), ("FAILURE", ["kd:F"])], None),
    ({"name": "if_then_else",
      "xml": _tree('<IfThenElse><ScriptCondition code="n > 2"/>'
                   '<Scripted name="then" results="RUNNING;SUCCESS"/>'
                   '<Scripted name="else" results="FAILURE"/></IfThenElse>'),
      "blackboard": _set(n=3),
      "steps": [T, {"set": _set(n=0)}, T, T]},
     [("RUNNING", ["then:R"]), ("SUCCESS", ["then:S"]), ("FAILURE", ["else:F"])], None),
    ({"name": "while_do_else",
      "xml": _tree('<WhileDoElse><ScriptCondition code="ok"/>'
                   '<Scripted name="do" results="RUNNING"/>'
                   '<Scripted name="else" results="RUNNING;SUCCESS"/></WhileDoElse>'),
      "blackboard": _set(ok=True),
      "steps": [T, {"set": _set(ok=False)}, T, T, {"set": _set(ok=True)}, T]},
     [("RUNNING", ["do:R"]), ("RUNNING", ["do:halt", "else:R"]), ("SUCCESS", ["else:S"]),
      ("RUNNING", ["do:R"])], None),
    ({"name": "inverter",
      "xml": _tree('<Inverter><Scripted name="a" results="RUNNING;FAILURE"/></Inverter>'),
      "steps": [T, T]},
     [("RUNNING", ["a:R"]), ("SUCCESS", ["a:F"])], None),
    ({"name": "script_blackboard_ints_subtree",
      "xml": _tree('<Sequence><Script code="n := n + 1"/><ScriptCondition code="n > 4"/>'
                   '<SubTree ID="Sub" _autoremap="true"/></Sequence>',
                   '<BehaviorTree ID="Sub"><Scripted name="s" results="SUCCESS"/></BehaviorTree>'),
      "blackboard": _set(n=3),
      "steps": [T, T]},
     [("FAILURE", []), ("SUCCESS", ["s:S"])], None),
    ({"name": "err_build_unknown_node", "xml": _tree("<NoSuchNode/>"), "steps": [T]},
     [], "build failed"),
    ({"name": "err_missing_script", "xml": _tree('<Scripted name="zz"/>'), "steps": [T]},
     [], "no script"),
    ({"name": "err_tick_raises", "xml": _tree('<ScriptCondition code="nokey > 1"/>'),
      "steps": [T]},
     [(None, [])], "raised"),
    ({"name": "repeat_forever_sync_child_does_not_hang",
      "xml": _tree('<Repeat num_cycles="-1"><AlwaysSuccess/></Repeat>'), "steps": [T, T]},
     [("RUNNING", []), ("RUNNING", [])], None),
    ({"name": "err_hang_guard", "timeout_s": 1.0,
      "xml": _tree('<Scripted name="a" results="RUNNING"/>'), "steps": [T, {"sleep_ms": 3000}, T]},
     [("RUNNING", ["a:R"])], "time limit"),
    ({"name": "independence_after_errors",
      "xml": _tree('<Scripted name="a" results="SUCCESS"/>'), "steps": [T]},
     [("SUCCESS", ["a:S"])], None),
]


def selftest(fork=True):
    cases = [c for c in SELFTEST if fork or c[0]["name"] != "err_hang_guard"]  # no limit unforked
    doc = {"cases": [c for c, _, _ in cases]}
    t0 = time.perf_counter()
    res = run_all(doc, fork=fork)
    wall = time.perf_counter() - t0
    print(f"BT.CPP {res['btcpp_version']} via behaviortreepy {res['behaviortreepy_version']}")
    bad = 0
    for (case, expect, err_sub), r in zip(cases, res["cases"]):
        names = {n["uid"]: n["name"] for n in r["nodes"]}
        print(f"\n=== {r['name']}  ({r['elapsed_ms']} ms)")
        for n in r["nodes"]:
            print(f"    node {n['uid']}: {n['id']} name={n['name']!r} path={n['path']!r}")
        got = []
        for s in r["steps"]:
            if "transitions" not in s:
                print(f"  {s['kind']}")
                continue
            got.append((s.get("root"), s["calls"]))
            tr = ", ".join(f"{u}:{names.get(u, u)} {a[0]}>{b[0]}" for u, a, b in s["transitions"])
            st = " ".join(f"{names.get(n['uid'])}={x[0]}" for n, x in zip(r["nodes"], s["statuses"]))
            print(f"  {s['kind']:5} -> {s.get('root')}  calls={s['calls']}")
            print(f"        transitions: {tr}")
            print(f"        statuses:    {st}")
            if s.get("error"):
                print(f"        error: {s['error']}")
        if r["error"]:
            print(f"  ERROR: {r['error']}")
        ok = got == expect and ((err_sub is None and r["error"] is None)
                                or (err_sub is not None and err_sub in (r["error"] or "")))
        for s in r["steps"]:  # a finished root is reset to IDLE by the tree
            if s.get("root") and s["statuses"][0] != ("RUNNING" if s["root"] == "RUNNING" else "IDLE"):
                ok = False
        if not ok:
            bad += 1
            print(f"  !!! MISMATCH: expected {expect} error~{err_sub!r}")
    timed = [r["elapsed_ms"] for r in res["cases"] if r["name"] != "err_hang_guard"]
    print(f"\n{len(cases) - bad}/{len(cases)} self-test cases as expected; "
          f"per case (excluding the hang guard): mean {sum(timed) / len(timed):.1f} ms, "
          f"max {max(timed):.1f} ms; wall {wall:.2f} s")
    return 1 if bad else 0


def main(argv):
    fork = "--no-fork" not in argv
    timeout = None
    if "--timeout" in argv:
        timeout = float(argv[argv.index("--timeout") + 1])
    if "-h" in argv or "--help" in argv:
        print(__doc__)
        return 0
    if "--selftest" in argv:
        return selftest(fork)
    try:
        doc = json.load(sys.stdin)
    except ValueError as e:
        json.dump({"error": f"bad input JSON: {e}", "cases": []}, sys.stdout)
        sys.stdout.write("\n")
        return 2
    res = run_all(doc, timeout, fork)
    json.dump(res, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
