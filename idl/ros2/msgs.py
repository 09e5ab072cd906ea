#!/usr/bin/env python3
"""The ROS 2 interface package wla3_msgs (idl/ros2/wla3_msgs) from the robot-facing IDL.

idl/ros2/*.idl is the one source of truth: fastddsgen compiles it into the wla3 programs,
and this script writes the .msg files a ROS 2 workspace builds with ament.

  msgs.py write IDL... MSG_DIR    write MSG_DIR/<Struct>.msg for every struct of the IDL
  msgs.py check IDL... MSG_DIR    exit 1, naming each file, when MSG_DIR differs from what
                                  `write` would produce (a drift between IDL and .msg)
  msgs.py idl MSG_DIR OUT.idl     the DDS IDL a ROS 2 middleware compiles from those .msg
                                  files (ROS 2's naming: pkg::msg::dds_::Name_), read from
                                  the .msg files alone; the Cyclone interop test builds its
                                  types from it, so a .msg that does not match the wire of
                                  the IDL fails there

How the IDL maps to .msg:
  - IDL types to ROS 2 primitives (long -> int32, unsigned long long -> uint64, ...);
    sequence<T> -> T[], sequence<octet> -> uint8[] (as sensor_msgs/Image's data);
  - a struct Time of int32 sec and uint32 nanosec is builtin_interfaces/Time (the same
    wire layout), and gets no .msg of its own;
  - fixed arrays of two dimensions, which .msg cannot express, are flattened row-major
    (float a[30][32] -> float32[960] a, the same bytes in CDR) with their shape as
    constants: A_ROWS=30, A_COLS=32;
  - comments carry over as # comments.
The types stay final (plain CDR, no extensibility), as ROS 2's are.
"""

import os
import re
import sys

IDL_TO_MSG = {
    "boolean": "bool",
    "octet": "uint8",
    "char": "char",
    "float": "float32",
    "double": "float64",
    "int8": "int8",
    "uint8": "uint8",
    "short": "int16",
    "unsigned short": "uint16",
    "long": "int32",
    "unsigned long": "uint32",
    "long long": "int64",
    "unsigned long long": "uint64",
    "string": "string",
}
# The IDL a ROS 2 middleware compiles for each .msg primitive (uint8 as octet: one byte
# on the wire either way, and every IDL compiler knows octet).
MSG_TO_IDL = {
    "bool": "boolean",
    "byte": "octet",
    "char": "octet",
    "uint8": "octet",
    "int8": "int8",
    "float32": "float",
    "float64": "double",
    "int16": "short",
    "uint16": "unsigned short",
    "int32": "long",
    "uint32": "unsigned long",
    "int64": "long long",
    "uint64": "unsigned long long",
    "string": "string",
}
TIME = ("builtin_interfaces", "Time")
TIME_FIELDS = [("int32", "sec", []), ("uint32", "nanosec", [])]
FIELD = re.compile(r"^(?P<type>[A-Za-z_][A-Za-z0-9_ ]*?|sequence<\s*[A-Za-z_][A-Za-z0-9_ ]*\s*>)"
                   r"\s+(?P<name>[a-z][a-z0-9_]*)(?P<dims>(\s*\[\d+\])*)\s*;\s*(//\s?(?P<doc>.*))?$")


class Error(Exception):
    pass


class Struct:
    def __init__(self, name, doc, where):
        self.name, self.doc, self.where = name, doc, where
        self.fields = []  # (idl type, name, [dims], doc lines, trailing doc)


def parse_idl(path):
    """The structs of module wla3_msgs::msg in `path`, in order."""
    structs, pending, current, modules = [], [], None, []
    with open(path) as f:
        lines = f.read().splitlines()
    for number, raw in enumerate(lines, 1):
        line = raw.strip()
        where = f"{path}:{number}"
        if not line:
            pending = [] if current is None else pending
            continue
        if line.startswith("//"):
            pending.append(line[2:].strip())
            continue
        m = re.match(r"^module\s+(\w+)\s*\{$", line)
        if m:
            modules.append(m.group(1))
            pending = []
            continue
        m = re.match(r"^struct\s+(\w+)\s*\{$", line)
        if m:
            if modules != ["wla3_msgs", "msg"]:
                raise Error(f"{where}: struct {m.group(1)} outside module wla3_msgs::msg")
            current = Struct(m.group(1), pending, where)
            pending = []
            continue
        if line.startswith("};"):
            if current is not None:
                structs.append(current)
                current = None
            elif modules:
                modules.pop()
            pending = []
            continue
        if current is None:
            raise Error(f"{where}: expected a module, a struct or a comment: {line}")
        m = FIELD.match(line)
        if not m:
            raise Error(f"{where}: cannot read the member of {current.name}: {line}")
        dims = [int(d) for d in re.findall(r"\[(\d+)\]", m.group("dims") or "")]
        current.fields.append((" ".join(m.group("type").split()), m.group("name"), dims,
                               pending, m.group("doc")))
        pending = []
    if current is not None or modules:
        raise Error(f"{path}: unterminated struct or module")
    return structs


def msg_type(idl_type, known, where):
    seq = re.match(r"^sequence<\s*(.+?)\s*>$", idl_type)
    base = seq.group(1) if seq else idl_type
    if base in IDL_TO_MSG:
        t = IDL_TO_MSG[base]
    elif base in known:
        t = "/".join(known[base]) if known[base][0] != "wla3_msgs" else known[base][1]
    else:
        raise Error(f"{where}: type '{base}' has no ROS 2 form (not a primitive nor a struct "
                    "declared before it)")
    return t + ("[]" if seq else "")


def render_msg(struct, source, known):
    out = [f"# Generated from {source} by idl/ros2/msgs.py; do not edit."]
    out += [f"# {d}".rstrip() for d in struct.doc]
    for idl_type, name, dims, doc, trailing in struct.fields:
        where = f"{struct.where} ({struct.name}.{name})"
        t = msg_type(idl_type, known, where)
        out += [f"# {d}".rstrip() for d in doc]
        if len(dims) > 2:
            raise Error(f"{where}: {len(dims)}-dimensional arrays have no .msg form here")
        if len(dims) == 2:
            upper = name.upper()
            out.append(f"uint32 {upper}_ROWS={dims[0]}")
            out.append(f"uint32 {upper}_COLS={dims[1]}")
            shape = f"{upper}_ROWS x {upper}_COLS, row-major"
            trailing = f"{trailing} ({shape})" if trailing else shape
            t += f"[{dims[0] * dims[1]}]"
        elif len(dims) == 1:
            t += f"[{dims[0]}]"
        out.append(f"{t} {name}" + (f"  # {trailing}" if trailing else ""))
    return "\n".join(out) + "\n"


def expected_msgs(idl_paths):
    """{file name: text} of every .msg the IDL files define."""
    known, files = {}, {}
    for path in idl_paths:
        source = "idl/ros2/" + os.path.basename(path)
        for s in parse_idl(path):
            if s.name == TIME[1]:
                layout = [(IDL_TO_MSG.get(t, t), n, d) for t, n, d, _, _ in s.fields]
                if layout != TIME_FIELDS:
                    raise Error(f"{s.where}: struct Time is not builtin_interfaces/Time's layout "
                                "(int32 sec, uint32 nanosec)")
                known[s.name] = TIME
                continue
            if s.name + ".msg" in files:
                raise Error(f"{s.where}: struct {s.name} is defined twice")
            files[s.name + ".msg"] = render_msg(s, source, known)
            known[s.name] = ("wla3_msgs", s.name)
    return files


def write(idl_paths, msg_dir):
    os.makedirs(msg_dir, exist_ok=True)
    files = expected_msgs(idl_paths)
    for name in os.listdir(msg_dir):
        if name.endswith(".msg") and name not in files:
            os.remove(os.path.join(msg_dir, name))
    for name, text in files.items():
        with open(os.path.join(msg_dir, name), "w") as f:
            f.write(text)
    return 0


def check(idl_paths, msg_dir):
    files = expected_msgs(idl_paths)
    present = {n for n in os.listdir(msg_dir) if n.endswith(".msg")} if os.path.isdir(msg_dir) else set()
    problems = [f"{msg_dir}/{n}: no struct of the IDL defines it" for n in sorted(present - set(files))]
    for name, text in sorted(files.items()):
        path = os.path.join(msg_dir, name)
        if name not in present:
            problems.append(f"{path}: missing")
            continue
        with open(path) as f:
            have = f.read()
        if have != text:
            a, b = have.splitlines(), text.splitlines()
            line = next((i for i in range(min(len(a), len(b))) if a[i] != b[i]), min(len(a), len(b)))
            problems.append(f"{path}:{line + 1}: differs from the IDL's form: "
                            f"{a[line] if line < len(a) else '<end>'!r} != "
                            f"{b[line] if line < len(b) else '<end>'!r}")
    for p in problems:
        print(p, file=sys.stderr)
    if problems:
        print("msgs.py: regenerate with: idl/ros2/msgs.py write idl/ros2/robot.idl "
              "idl/ros2/policy.idl idl/ros2/wla3_msgs/msg", file=sys.stderr)
        return 1
    print(f"msgs.py: {len(files)} .msg files match the IDL")
    return 0


def parse_msg(path):
    """[(type, array suffix, name)] of the fields of one .msg file (constants skipped)."""
    fields = []
    with open(path) as f:
        for number, raw in enumerate(f, 1):
            line = raw.split("#", 1)[0].strip()
            if not line:
                continue
            m = re.match(r"^([A-Za-z_][A-Za-z0-9_/]*)(\[\d*\])?\s+([A-Za-z][A-Za-z0-9_]*)\s*(=.*)?$", line)
            if not m:
                raise Error(f"{path}:{number}: cannot read: {line}")
            if m.group(4):  # a constant: not on the wire
                continue
            fields.append((m.group(1), m.group(2) or "", m.group(3)))
    return fields


def to_idl(msg_dir, out_path):
    """The IDL of the .msg files under ROS 2's DDS names, in dependency order."""
    msgs = {n[:-4]: parse_msg(os.path.join(msg_dir, n))
            for n in sorted(os.listdir(msg_dir)) if n.endswith(".msg")}
    done, order = set(), []

    def visit(name, chain):
        if name in done:
            return
        if name in chain:
            raise Error(f"{msg_dir}: {name}.msg includes itself through {' -> '.join(chain)}")
        for t, _, _ in msgs[name]:
            if t in msgs:
                visit(t, chain + [name])
        done.add(name)
        order.append(name)

    for name in msgs:
        visit(name, [])

    def idl_type(t, where):
        if t in MSG_TO_IDL:
            return MSG_TO_IDL[t]
        if t == "builtin_interfaces/Time":
            return "builtin_interfaces::msg::dds_::Time_"
        if t in msgs:
            return f"wla3_msgs::msg::dds_::{t}_"
        raise Error(f"{where}: type '{t}' is neither a primitive, builtin_interfaces/Time nor "
                    "a message of the package")

    out = ["// Generated from idl/ros2/wla3_msgs/msg by idl/ros2/msgs.py idl; do not edit.",
           "module builtin_interfaces { module msg { module dds_ {",
           "struct Time_ { long sec; unsigned long nanosec; };",
           "}; }; };",
           "module wla3_msgs { module msg { module dds_ {"]
    for name in order:
        out.append(f"struct {name}_ {{")
        for t, suffix, field in msgs[name]:
            base = idl_type(t, f"{msg_dir}/{name}.msg ({field})")
            if suffix == "[]":
                out.append(f"  sequence<{base}> {field};")
            else:
                out.append(f"  {base} {field}{suffix};")
        out.append("};")
    out.append("}; }; };")
    with open(out_path, "w") as f:
        f.write("\n".join(out) + "\n")
    return 0


def main(argv):
    usage = ("usage: msgs.py write IDL... MSG_DIR | msgs.py check IDL... MSG_DIR | "
             "msgs.py idl MSG_DIR OUT.idl")
    try:
        if len(argv) >= 3 and argv[0] in ("write", "check"):
            return (write if argv[0] == "write" else check)(argv[1:-1], argv[-1])
        if len(argv) == 3 and argv[0] == "idl":
            return to_idl(argv[1], argv[2])
    except (Error, OSError) as e:
        print(f"msgs.py: {e}", file=sys.stderr)
        return 1
    print(usage, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
