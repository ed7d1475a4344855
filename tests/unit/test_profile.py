"""Command profiles: zero-order hold, the CSV and TOML forms, and every broken
file refused with a ProfileError naming the file and the row."""

import pytest

from simnode.profile import Command, Profile, ProfileError


def write(tmp_path, text, name="profile.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


# ---------------------------------------------------------------------------
# zero-order hold
@pytest.fixture
def prof():
    return Profile(
        [Command(10.0, 40.0, 0.0), Command(20.0, 30.0, 45.0), Command(35.0, None, -45.0, True)]
    )


def test_before_first_row_is_none(prof):
    assert prof.at(0.0) is None
    assert prof.at(9.99) is None
    assert prof.at(-1e6) is None


def test_exactly_at_a_row(prof):
    assert prof.at(10.0) is prof.commands[0]
    assert prof.at(20.0) is prof.commands[1]
    assert prof.at(35.0) is prof.commands[2]


def test_a_tick_a_hair_before_a_row_counts_as_at_it(prof):
    # ticks are k/rate_hz in floating point: 0.1 * 200 may land just below 20
    assert prof.at(20.0 - 1e-12) is prof.commands[1]


def test_between_rows_holds_the_earlier(prof):
    assert prof.at(10.001) is prof.commands[0]
    assert prof.at(19.99) is prof.commands[0]
    assert prof.at(25.0) is prof.commands[1]


def test_after_last_row_holds_it(prof):
    assert prof.at(36.0) is prof.commands[2]
    assert prof.at(1e9) is prof.commands[2]


def test_same_time_twice_last_wins(tmp_path):
    p = Profile.load(write(tmp_path, "t_s,alpha_deg,bank_deg\n0,40,0\n5,30,0\n5,20,10\n"))
    assert p.at(5.0).alpha_deg == 20.0
    assert p.at(4.0).alpha_deg == 40.0


# ---------------------------------------------------------------------------
# file forms
def test_csv_without_jettison_column(tmp_path):
    path = write(tmp_path, "t_s,alpha_deg,bank_deg\n0,40,0\n12.5,30,-20\n")
    p = Profile.load(path)
    assert p.src == str(path)
    assert p.commands == [Command(0.0, 40.0, 0.0, False), Command(12.5, 30.0, -20.0, False)]
    assert p.at(13.0).bank_deg == -20.0


def test_csv_with_jettison_column(tmp_path):
    p = Profile.load(
        write(tmp_path, "t_s,alpha_deg,bank_deg,jettison\n0,40,0,0\n100,40,0,1\n200,35,10,\n")
    )
    assert [c.jettison for c in p.commands] == [False, True, False]
    assert p.at(150.0).jettison is True


def test_csv_columns_in_any_order_and_empty_cells(tmp_path):
    # an empty cell commands nothing for that axis (the trim / last command holds)
    p = Profile.load(write(tmp_path, "bank_deg,t_s\n30,0\n,10\n"))
    assert p.commands == [Command(0.0, None, 30.0), Command(10.0, None, None)]


def test_csv_comments_blank_lines_and_spaces(tmp_path):
    p = Profile.load(
        write(
            tmp_path,
            "# a comment\n\nt_s, alpha_deg, bank_deg\n"
            "  # indented comment\n0, 40, 0\n\n10, 30, 20\n",
        )
    )
    assert p.commands == [Command(0.0, 40.0, 0.0), Command(10.0, 30.0, 20.0)]


def test_csv_jettison_words(tmp_path):
    p = Profile.load(write(tmp_path, "t_s,jettison\n0,no\n1,yes\n2,false\n3,TRUE\n"))
    assert [c.jettison for c in p.commands] == [False, True, False, True]


def test_toml_command_tables(tmp_path):
    p = Profile.load(
        write(
            tmp_path,
            """
# a TOML profile
[[command]]
t_s = 0
alpha_deg = 40.0
bank_deg = 0.0

[[command]]
t_s = 50.0
bank_deg = 60.0

[[command]]
t_s = 80.0
jettison = true
""",
            "profile.toml",
        )
    )
    assert p.commands == [
        Command(0.0, 40.0, 0.0, False),
        Command(50.0, None, 60.0, False),
        Command(80.0, None, None, True),
    ]
    assert p.at(60.0).bank_deg == 60.0 and p.at(60.0).alpha_deg is None


def test_toml_suffix_is_case_insensitive(tmp_path):
    p = Profile.load(write(tmp_path, "[[command]]\nt_s = 1.0\nalpha_deg = 5.0\n", "P.TOML"))
    assert p.commands == [Command(1.0, 5.0, None)]


# ---------------------------------------------------------------------------
# broken files: (id, file name, text, [words the message must hold besides the path])
BROKEN = [
    (
        "missing-header",
        "p.csv",
        "0,40,0\n10,30,20\n",
        ["line 1", "header", "t_s,alpha_deg,bank_deg", "'0,40,0'"],
    ),
    (
        "header-after-comment-lacks-t_s",
        "p.csv",
        "# c\nalpha_deg,bank_deg\n40,0\n",
        ["line 2", "header", "t_s"],
    ),
    (
        "unknown-column",
        "p.csv",
        "t_s,alpha_deg,bank_deg,foo\n0,40,0,1\n",
        ["line 1", "'foo'", "allowed: t_s, alpha_deg, bank_deg, jettison"],
    ),
    (
        "duplicate-column",
        "p.csv",
        "t_s,alpha_deg,alpha_deg\n0,40,30\n",
        ["line 1", "'alpha_deg'", "twice"],
    ),
    (
        "non-numeric",
        "p.csv",
        "t_s,alpha_deg,bank_deg\n0,40,0\n10,abc,20\n",
        ["row 2 (line 3)", "alpha_deg", "'abc'", "not a number"],
    ),
    (
        "non-numeric-time",
        "p.csv",
        "t_s,alpha_deg,bank_deg\nsoon,40,0\n",
        ["row 1 (line 2)", "t_s", "'soon'", "not a number"],
    ),
    (
        "nan",
        "p.csv",
        "t_s,alpha_deg,bank_deg\n0,nan,0\n",
        ["row 1 (line 2)", "alpha_deg", "'nan'", "finite"],
    ),
    (
        "inf",
        "p.csv",
        "t_s,alpha_deg,bank_deg\n0,40,0\n5,40,-inf\n",
        ["row 2 (line 3)", "bank_deg", "'-inf'", "finite"],
    ),
    (
        "inf-time",
        "p.csv",
        "t_s,alpha_deg,bank_deg\ninf,40,0\n",
        ["row 1 (line 2)", "t_s", "'inf'", "finite"],
    ),
    (
        "time-backwards",
        "p.csv",
        "t_s,alpha_deg,bank_deg\n0,40,0\n10,30,20\n5,30,20\n",
        ["row 3 (line 4)", "t_s = 5", "back in time", "after 10"],
    ),
    (
        "time-backwards-lines-skip-comments",
        "p.csv",
        "t_s,alpha_deg,bank_deg\n# note\n10,30,20\n\n5,30,20\n",
        ["row 2 (line 5)", "back in time"],
    ),
    ("missing-time", "p.csv", "t_s,alpha_deg,bank_deg\n,40,0\n", ["row 1 (line 2)", "missing t_s"]),
    (
        "too-many-values",
        "p.csv",
        "t_s,alpha_deg,bank_deg\n0,40,0,1\n",
        ["row 1 (line 2)", "4 values", "3 columns"],
    ),
    (
        "bad-jettison",
        "p.csv",
        "t_s,alpha_deg,bank_deg,jettison\n0,40,0,maybe\n",
        ["row 1 (line 2)", "jettison", "'maybe'", "0 or 1"],
    ),
    ("empty-file", "p.csv", "", ["empty file", "t_s,alpha_deg,bank_deg"]),
    ("only-comments", "p.csv", "# nothing\n\n", ["empty file"]),
    ("header-only", "p.csv", "t_s,alpha_deg,bank_deg\n", ["no commands"]),
    # TOML
    ("toml-syntax", "p.toml", "[[command]\nt_s = 0\n", ["not valid TOML", "line 1"]),
    ("toml-empty", "p.toml", "", ["empty file", "[[command]]"]),
    ("toml-unknown-top-key", "p.toml", "[[commands]]\nt_s = 0.0\n", ["'commands'", "[[command]]"]),
    ("toml-command-not-tables", "p.toml", "command = 3\n", ["`command`", "3", "[[command]]"]),
    ("toml-command-list-of-numbers", "p.toml", "command = [1, 2]\n", ["row 1", "not a table"]),
    (
        "toml-unknown-key",
        "p.toml",
        "[[command]]\nt_s = 0.0\n[[command]]\nt_s = 1.0\nalpah_deg = 4.0\n",
        ["row 2", "'alpah_deg'", "allowed: t_s, alpha_deg, bank_deg, jettison"],
    ),
    (
        "toml-string-value",
        "p.toml",
        "[[command]]\nt_s = 0.0\nalpha_deg = 'high'\n",
        ["row 1", "alpha_deg", "'high'", "not a number"],
    ),
    (
        "toml-bool-value",
        "p.toml",
        "[[command]]\nt_s = 0.0\nbank_deg = true\n",
        ["row 1", "bank_deg", "True", "not a number"],
    ),
    (
        "toml-nan",
        "p.toml",
        "[[command]]\nt_s = 0.0\nalpha_deg = nan\n",
        ["row 1", "alpha_deg", "nan", "finite"],
    ),
    ("toml-missing-time", "p.toml", "[[command]]\nalpha_deg = 4.0\n", ["row 1", "missing t_s"]),
    (
        "toml-time-backwards",
        "p.toml",
        "[[command]]\nt_s = 5.0\n[[command]]\nt_s = 1.0\n",
        ["row 2", "back in time"],
    ),
    (
        "toml-bad-jettison",
        "p.toml",
        "[[command]]\nt_s = 0.0\njettison = 'later'\n",
        ["row 1", "jettison", "'later'", "0 or 1"],
    ),
]


@pytest.mark.parametrize("name,text,words", [b[1:] for b in BROKEN], ids=[b[0] for b in BROKEN])
def test_broken_profile_is_refused(tmp_path, name, text, words):
    path = write(tmp_path, text, name)
    with pytest.raises(ProfileError) as ei:
        Profile.load(path)
    msg = str(ei.value)
    assert msg.startswith(f"{path}: "), msg
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, f"{w!r} missing: {msg}"


def test_unreadable_profile(tmp_path):
    with pytest.raises(ProfileError) as ei:
        Profile.load(tmp_path / "nope.csv")
    assert str(tmp_path / "nope.csv") in str(ei.value) and "cannot read" in str(ei.value)
    p = tmp_path / "bin.csv"
    p.write_bytes(b"t_s,alpha_deg\n0,\xff\n")
    with pytest.raises(ProfileError, match="cannot read"):
        Profile.load(p)


def test_profile_error_is_a_value_error():
    assert issubclass(ProfileError, ValueError)
