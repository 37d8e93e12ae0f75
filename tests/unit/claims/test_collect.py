"""Collecting claims from claim files: order, globs, dedupe, and clear one-line errors."""

import sys
import textwrap

import pytest

from apfcheck.claims import collect
from apfcheck.claims.collect import collect_claims
from apfcheck.errors import ClaimCollectionError, InvalidArgument


def write(path, body):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(body))
    return path


def claim_file(path, *ids):
    """A claim file with one claim per id, in the order given."""
    body = ["from apfcheck.claims import Verdict, claim", ""]
    for i, claim_id in enumerate(ids):
        body += [
            f"@claim(id={claim_id!r}, source='s', statement='t', scenarios='any')",
            f"def check_{i}(ctx):",
            "    return Verdict.proved('ok')",
            "",
        ]
    return write(path, "\n".join(body))


def ids(claims):
    return [c.spec.id for c in claims]


def test_collects_in_file_then_definition_order(tmp_path):
    claim_file(tmp_path / "claim_b.py", "b.second", "b.first")
    claim_file(tmp_path / "claim_a.py", "a.only")
    claims = collect_claims([tmp_path], include_builtin=False)
    # Files sorted by path; claims within a file in the order they are defined.
    assert ids(claims) == ["a.only", "b.second", "b.first"]
    assert claims[0].path == (tmp_path / "claim_a.py").resolve()
    assert not claims[0].builtin
    assert claims[0].func(None).message == "ok"


def test_given_paths_keep_their_order_and_files_are_taken_whatever_their_name(tmp_path):
    claim_file(tmp_path / "z" / "claim_z.py", "z.one")
    explicit = claim_file(tmp_path / "helpers_not_matching.py", "h.one")
    claims = collect_claims([tmp_path / "z", explicit], include_builtin=False)
    assert ids(claims) == ["z.one", "h.one"]


def test_glob_and_recursion(tmp_path):
    claim_file(tmp_path / "deep" / "er" / "claim_x.py", "x.deep")
    claim_file(tmp_path / "check_y.py", "y.top")
    assert ids(collect_claims([tmp_path], include_builtin=False)) == ["x.deep"]
    assert ids(collect_claims([tmp_path], glob="check_*.py", include_builtin=False)) == ["y.top"]


def test_same_file_twice_is_collected_once(tmp_path):
    path = claim_file(tmp_path / "claim_a.py", "a.one")
    claims = collect_claims([tmp_path, path, tmp_path / "." / "claim_a.py"], include_builtin=False)
    assert ids(claims) == ["a.one"]


def test_only_functions_defined_in_the_file_are_collected(tmp_path, monkeypatch):
    monkeypatch.delitem(sys.modules, "claim_a", raising=False)
    claim_file(tmp_path / "claim_a.py", "a.one")
    write(tmp_path / "claim_b.py", """\
        from claim_a import check_0  # a helper next to the file can be imported
        from apfcheck.claims import Verdict, claim

        @claim(id="b.one", source="s", statement="t", scenarios="any")
        def check_b(ctx):
            return check_0(ctx)

        NOT_A_FUNCTION = 3
        def undecorated(ctx):
            pass
        """)
    claims = collect_claims([tmp_path], include_builtin=False)
    assert ids(claims) == ["a.one", "b.one"]
    sys.modules.pop("claim_a", None)  # imported by plain name from claim_b.py


def test_duplicate_ids_name_both_files(tmp_path):
    first = claim_file(tmp_path / "claim_a.py", "same.id")
    second = claim_file(tmp_path / "claim_b.py", "same.id")
    with pytest.raises(ClaimCollectionError) as info:
        collect_claims([tmp_path], include_builtin=False)
    message = str(info.value)
    assert "'same.id'" in message
    assert str(second.resolve()) in message and str(first.resolve()) in message
    assert "\n" not in message


def test_import_error_is_one_line_naming_the_file(tmp_path):
    bad = write(tmp_path / "claim_bad.py", "import definitely_not_a_module_xyz\n")
    with pytest.raises(ClaimCollectionError) as info:
        collect_claims([tmp_path], include_builtin=False)
    message = str(info.value)
    assert message.startswith(f"{bad.resolve()}: import failed: ModuleNotFoundError")
    assert "\n" not in message
    assert not any("claim_bad" in name for name in sys.modules)


def test_syntax_error_is_a_collection_error(tmp_path):
    write(tmp_path / "claim_bad.py", "def broken(:\n")
    with pytest.raises(ClaimCollectionError, match="import failed: SyntaxError"):
        collect_claims([tmp_path], include_builtin=False)


def test_invalid_claim_arguments_fail_at_collection(tmp_path):
    write(tmp_path / "claim_bad.py", """\
        from apfcheck.claims import claim

        @claim(id="Bad Id", source="s", statement="t")
        def check(ctx):
            pass
        """)
    with pytest.raises(ClaimCollectionError, match="InvalidArgument: id must match"):
        collect_claims([tmp_path], include_builtin=False)


def test_missing_path_and_empty_glob_are_invalid(tmp_path):
    with pytest.raises(InvalidArgument, match="no such file or directory"):
        collect_claims([tmp_path / "nope"], include_builtin=False)
    with pytest.raises(InvalidArgument, match="glob"):
        collect_claims([tmp_path], glob="", include_builtin=False)


def test_two_files_with_one_name_in_different_folders_do_not_clash(tmp_path):
    claim_file(tmp_path / "one" / "claim_a.py", "one.a")
    claim_file(tmp_path / "two" / "claim_a.py", "two.a")
    claims = collect_claims([tmp_path], include_builtin=False)
    assert ids(claims) == ["one.a", "two.a"]
    assert claims[0].func.__module__ != claims[1].func.__module__


@pytest.fixture
def shipped(tmp_path, monkeypatch):
    """A stand-in for apfcheck.proofs: an importable package with two claim files."""
    root = tmp_path / "site"
    package = root / "fake_shipped_claims"
    write(package / "__init__.py", "")
    write(package / "_helpers.py", "VALUE = 'from helper'\n")
    write(package / "claim_s1.py", """\
        from apfcheck.claims import Verdict, claim
        from ._helpers import VALUE

        @claim(id="s1.shipped", source="s", statement="t")
        def check(ctx):
            return Verdict.proved(VALUE)
        """)
    claim_file(package / "claim_s2.py", "s2.shipped")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setattr(collect, "BUILTIN_PACKAGE", "fake_shipped_claims")
    monkeypatch.chdir(tmp_path)  # no proofs/ here unless a test makes one
    yield package
    for name in [n for n in sys.modules if n.startswith("fake_shipped_claims")]:
        del sys.modules[name]


def test_builtin_claims_are_imported_as_package_modules(shipped):
    claims = collect_claims()
    assert ids(claims) == ["s1.shipped", "s2.shipped"]
    assert all(c.builtin for c in claims)
    # The relative import works because the file is imported under its package name.
    assert claims[0].func.__module__ == "fake_shipped_claims.claim_s1"
    assert claims[0].func(None).message == "from helper"


def test_given_file_replaces_builtin_file_of_the_same_name(shipped, tmp_path):
    mine = claim_file(tmp_path / "mine" / "claim_s2.py", "s2.mine")
    claims = collect_claims([mine])
    assert ids(claims) == ["s1.shipped", "s2.mine"]
    assert [c.builtin for c in claims] == [True, False]


def test_checkout_proofs_folder_is_collected_only_without_paths(shipped, tmp_path):
    claim_file(tmp_path / "proofs" / "claim_s1.py", "s1.checkout")
    claim_file(tmp_path / "proofs" / "claim_extra.py", "extra.checkout")
    assert ids(collect_claims()) == ["s2.shipped", "extra.checkout", "s1.checkout"]
    other = claim_file(tmp_path / "elsewhere" / "claim_o.py", "o.given")
    assert ids(collect_claims([other])) == ["s1.shipped", "s2.shipped", "o.given"]
    assert ids(collect_claims(include_builtin=False)) == []


def test_checkout_that_is_the_builtin_folder_is_not_collected_twice(shipped, monkeypatch):
    # Another test of this process may have imported the checkout's real proofs package: set
    # it aside (restored afterwards), so that "proofs" here is the fake checkout's.
    for name in [n for n in sys.modules if n == "proofs" or n.startswith("proofs.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.chdir(shipped.parent)
    shipped.rename(shipped.parent / "proofs")  # the layout of a checkout: proofs/ is the package
    monkeypatch.setattr(collect, "BUILTIN_PACKAGE", "proofs")
    claims = collect_claims()
    assert ids(claims) == ["s1.shipped", "s2.shipped"]
    assert all(c.builtin for c in claims)
    for name in [n for n in sys.modules if n == "proofs" or n.startswith("proofs.")]:
        del sys.modules[name]


def test_absent_builtin_package_means_no_builtin_claims(monkeypatch, tmp_path):
    monkeypatch.setattr(collect, "BUILTIN_PACKAGE", "no_such_package_for_apfcheck_tests")
    monkeypatch.chdir(tmp_path)
    assert collect.builtin_claims_dir() is None
    assert collect_claims() == []
