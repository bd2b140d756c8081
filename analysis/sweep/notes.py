"""Per-case notes grouped for a report: notes that differ only in their numbers become one clause with the
numbers' range and the cases named (up to NAMED_UP_TO).
"""
import re


#: a grouped note names its records up to this many (more: the CSV beside the report names them)
NAMED_UP_TO = 6
_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _clause_template(clause):
    """(the clause with every number replaced by a mark, its numbers as printed)."""
    return _NUMBER.sub("\0", clause), _NUMBER.findall(clause)


def _number_range(printed):
    """'a' when every record prints the same number, else 'lo to hi' (the smallest and the largest)."""
    if len(set(printed)) == 1:
        return printed[0]
    values = sorted(printed, key=float)
    return f"{values[0]} to {values[-1]}"


def grouped_notes(case_notes, lead):
    """One bullet per distinct clause of [(case, '; '-joined notes)]: the clause (its numbers as ranges over
    the records that print it), how many records print it and which; '' when no record has a note."""
    groups = {}
    for case, note in case_notes:
        if note.startswith("ok: "):
            note = note[4:]
        elif note == "ok":
            continue
        for clause in dict.fromkeys(c.strip() for c in note.split("; ")
                                    if c.strip() and "termination condition" not in c):
            template, numbers = _clause_template(clause)
            groups.setdefault(template, []).append((case, numbers))
    if not groups:
        return ""
    n = len(case_notes)
    lines = [lead + "\n"]
    for template, members in sorted(groups.items(), key=lambda kv: (-len(kv[1]), kv[0])):
        parts = template.split("\0")
        columns = list(zip(*[nums for _, nums in members])) if all(len(nums) == len(parts) - 1
                                                                      for _, nums in members) else None
        if columns is None:                    # the clause prints a varying count of numbers: show the first
            columns = [[x] for x in members[0][1]]
        text = parts[0] + "".join(_number_range(list(col)) + rest for col, rest in zip(columns, parts[1:]))
        cases = [c for c, _ in members]
        who = ("all" if len(cases) == n else ", ".join(f"`{c}`" for c in cases) if len(cases) <= NAMED_UP_TO
               else None)                  # many: the CSV names them
        lines.append(f"- {len(cases)} of {n}" + (f" ({who})" if who else "") + f": {text}")
    return "\n".join(lines) + "\n"
