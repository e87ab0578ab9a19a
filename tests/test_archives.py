"""Archives are untrusted input: a bad .ssp, .ssd, .ssv or FMU is refused with one message naming the
archive as the user gave it and the member, and nothing is written outside the extraction folder.

Every archive here is real: the robobee-hover archive of the session build with one member edited,
or a zip written in tmp_path. monkeypatch only lowers a limit, so that no test writes gigabytes.
"""

import os
import re
import zipfile

import pytest
from fmpy import extract

from fwmav.tools import ssp
from fwmav.tools.cli import main
from fwmav.tools.ssp import SspError, structure
from fwmav.tools.ssp import archive as zips
from fwmav.tools.ssp.archive import extract_archive, extract_fmu, repack
from fwmav.tools.ssp.structure import open_system, read_system

SSD = "SystemStructure.ssd"
PLANT_SSV = "parameters/robobee-hover/plant.ssv"


def original(build_dir):
    return build_dir / "ssp" / "robobee-hover.ssp"


def edited(build_dir, tmp_path, member, old, new, name="edited.ssp"):
    """A copy of the robobee-hover archive with the first `old` in `member` replaced by `new` (or the
    whole member, if old is None), named by a relative path, as a user would give it."""
    target = tmp_path / name
    with zipfile.ZipFile(original(build_dir)) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == member and old is None:
                data = new.encode()
            elif item.filename == member:
                assert old.encode() in data, (member, old)
                data = data.replace(old.encode(), new.encode(), 1)
            zout.writestr(item.filename, data)
    return relative(target)


def relative(path):
    return type(path)(os.path.relpath(path))


def zip_of(path, members):
    """A zip at `path` of {name: bytes | zipfile.ZipInfo-with-bytes (info, data)}."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in members.items():
            if isinstance(data, tuple):
                z.writestr(*data)
            else:
                z.writestr(name, data)
    return path


def refused(archive, work):
    """open_system refuses the archive; the message begins with the archive as given and a member,
    and never names the extraction folder."""
    with pytest.raises(SspError) as caught:
        open_system(archive, work)
    message = str(caught.value)
    assert message.startswith(f"{archive}: member "), message
    assert str(work) not in message and "\n" not in message
    return message


def fails(capsys, archive, tmp_path, build_dir):
    """`fwmav run ARCHIVE` exits 1 with one line on stderr, which names the archive and a member."""
    code = main(["run", str(archive), "--out", str(tmp_path / "out"), "--build", str(build_dir)])
    err = capsys.readouterr().err.strip()
    assert code == 1
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith(f"fwmav: error: {archive}: member "), err
    return err


def files_under(folder):
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*"))


# -- a valid archive ----------------------------------------------------------------------
def test_a_valid_archive_reads_as_it_did(build_dir, tmp_path):
    archive = relative(original(build_dir))
    system = open_system(archive, tmp_path / "work")
    before = read_system(extract_archive(archive, tmp_path / "plain"))
    assert [(c.name, c.step_size, c.parameters) for c in system.components] == [
        (c.name, c.step_size, c.parameters) for c in before.components
    ]
    assert (system.connections, system.stop_time, system.parameter_set) == (
        before.connections,
        before.stop_time,
        before.parameter_set,
    )
    plant = system.components[0]
    assert plant.fmu == (tmp_path / "work" / structure.ARCHIVE_FOLDER / "resources" / "Plant.fmu").resolve()
    assert plant.fmu_label == f"{archive}: member resources/Plant.fmu"


def test_extract_fmu_unpacks_what_fmpy_extract_does(build_dir, tmp_path):
    fmu = build_dir / "fmus" / "Plant.fmu"
    ours = extract_fmu(fmu, tmp_path / "ours", "plant")
    theirs = extract(str(fmu), unzipdir=str(tmp_path / "fmpy"))
    assert files_under(ours) == files_under(theirs)
    for name in files_under(ours):
        if (ours / name).is_file():
            assert (ours / name).read_bytes() == (theirs / name).read_bytes(), name


# -- the .ssd -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "name", ["../../escaped-by-name", "{tmp}/escaped-absolute", "sub/plant", "plant.x", "", "1plant", "plant\n"]
)
def test_a_component_name_that_is_not_an_identifier_is_refused_and_nothing_escapes(build_dir, tmp_path, name):
    name = name.replace("{tmp}", str(tmp_path))
    archive = edited(build_dir, tmp_path, SSD, '<ssd:Component name="plant"', f'<ssd:Component name="{name}"')
    work = tmp_path / "work"
    message = refused(archive, work)
    assert f"{archive}: member {SSD}: component name " in message and "is not a plain identifier" in message
    # where the master would have put the FMU, and what the name points at, hold nothing
    assert not (name and (work / name).exists()) and not (tmp_path / "escaped-absolute").exists()
    assert not (tmp_path.parent / "escaped-by-name").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["edited.ssp", "work"]
    assert [p.name for p in work.iterdir()] == [structure.ARCHIVE_FOLDER]


def test_a_component_name_that_climbs_out_is_refused_by_the_command_line(build_dir, tmp_path, capsys):
    archive = edited(build_dir, tmp_path, SSD, '<ssd:Component name="plant"', '<ssd:Component name="../../x"')
    assert "component name '../../x' is not a plain identifier" in fails(capsys, archive, tmp_path, build_dir)
    assert not (tmp_path.parent / "x").exists()


def test_a_duplicate_component_name_is_refused_by_name(build_dir, tmp_path, capsys):
    archive = edited(build_dir, tmp_path, SSD, '<ssd:Component name="mocap"', '<ssd:Component name="plant"')
    assert refused(archive, tmp_path / "work") == f"{archive}: member {SSD}: two components named plant"
    assert f"{archive}: member {SSD}: two components named plant" in fails(capsys, archive, tmp_path, build_dir)


@pytest.mark.parametrize("value", ["inf", "-inf", "nan", "1e999", "0", "-0.0005", "abc", ""])
def test_a_step_size_hint_must_be_finite_and_positive(build_dir, tmp_path, value):
    archive = edited(
        build_dir, tmp_path, SSD, '<osp:StepSizeHint value="0.0005" />', f'<osp:StepSizeHint value="{value}" />'
    )
    assert (
        refused(archive, tmp_path / "work")
        == f"{archive}: member {SSD}: component plant: step size {value!r} is not a finite number > 0"
    )


@pytest.mark.parametrize(
    "attribute, value, expected",
    [
        ("stopTime", "abc", "DefaultExperiment stopTime 'abc' is not a finite number > 0"),
        ("stopTime", "inf", "DefaultExperiment stopTime 'inf' is not a finite number > 0"),
        ("stopTime", "0", "DefaultExperiment stopTime '0' is not a finite number > 0"),
        ("stopTime", "-20", "DefaultExperiment stopTime '-20' is not a finite number > 0"),
        ("startTime", "1.0", "DefaultExperiment startTime '1.0': the master starts at 0"),
        ("startTime", "abc", "DefaultExperiment startTime 'abc': the master starts at 0"),
    ],
)
def test_the_default_experiment_is_checked(build_dir, tmp_path, attribute, value, expected):
    old = 'startTime="0.0"' if attribute == "startTime" else 'stopTime="20.0"'
    archive = edited(build_dir, tmp_path, SSD, old, f'{attribute}="{value}"')
    assert refused(archive, tmp_path / "work") == f"{archive}: member {SSD}: {expected}"


def test_a_stop_time_that_is_not_a_number_is_refused_by_the_command_line(build_dir, tmp_path, capsys):
    archive = edited(build_dir, tmp_path, SSD, 'stopTime="20.0"', 'stopTime="abc"')
    assert "DefaultExperiment stopTime 'abc'" in fails(capsys, archive, tmp_path, build_dir)


@pytest.mark.parametrize(
    "old, new, expected",
    [
        (
            'source="resources/Plant.fmu"',
            'source="../Plant.fmu"',
            "component plant: FMU '../Plant.fmu' has a '..' component",
        ),
        ('source="resources/Plant.fmu"', 'source="resources/../../Plant.fmu"', "has a '..' component"),
        ('source="resources/Plant.fmu"', 'source="/etc/passwd"', "component plant: FMU '/etc/passwd' is absolute"),
        ('source="resources/Plant.fmu"', 'source="file:///etc/passwd"', "is absolute"),
        ('source="resources/Plant.fmu"', 'source="resources\\Plant.fmu"', "has a backslash"),
        (
            'source="resources/Plant.fmu"',
            'source="resources/None.fmu"',
            "component plant: FMU 'resources/None.fmu' not found",
        ),
        ('source="resources/Plant.fmu"', 'source="resources"', "component plant: FMU 'resources' not found"),
        ('source="resources/Plant.fmu"', "", "component plant: FMU has no source"),
        (
            f'source="{PLANT_SSV}"',
            'source="../plant.ssv"',
            "component plant: parameter binding '../plant.ssv' has a '..'",
        ),
        (f'source="{PLANT_SSV}"', 'source="/tmp/plant.ssv"', "parameter binding '/tmp/plant.ssv' is absolute"),
        (f'source="{PLANT_SSV}"', 'source="parameters/none.ssv"', "parameter binding 'parameters/none.ssv' not found"),
        (f'source="{PLANT_SSV}"', "", "a ParameterBinding without a source"),
    ],
)
def test_a_source_is_a_relative_path_inside_the_archive_that_exists(build_dir, tmp_path, old, new, expected):
    archive = edited(build_dir, tmp_path, SSD, old, new)
    message = refused(archive, tmp_path / "work")
    assert message.startswith(f"{archive}: member {SSD}: ") and expected in message, message


def test_a_connection_names_its_connectors(build_dir, tmp_path):
    archive = edited(build_dir, tmp_path, SSD, 'endConnector="r1"', 'endConnector=""')
    assert (
        refused(archive, tmp_path / "work")
        == f"{archive}: member {SSD}: connection plant.r1 -> mocap.'': a connector name is missing"
    )


def test_a_system_without_components_is_refused(tmp_path):
    bare = tmp_path / "bare.ssp"
    zip_of(
        bare, {SSD: b'<ssd:SystemStructureDescription xmlns:ssd="%s" version="1.0" name="x"/>' % ssp.NS["ssd"].encode()}
    )
    assert (
        refused(relative(bare), tmp_path / "work2") == f"{relative(bare)}: member {SSD}: the system has no components"
    )


def test_an_ssd_in_a_folder_is_named_by_its_path(build_dir, tmp_path):
    folder = tmp_path / "folder"
    ssd = extract_archive(original(build_dir), folder)
    (folder / "resources" / "Link.fmu").symlink_to(build_dir / "fmus" / "Plant.fmu")
    text = ssd.read_text()
    ssd.write_text(text.replace('source="resources/Plant.fmu"', 'source="resources/Link.fmu"', 1))
    with pytest.raises(SspError) as caught:
        read_system(ssd)
    assert str(caught.value) == f"{ssd}: component plant: FMU 'resources/Link.fmu' leads outside the folder"


# -- the .ssv -----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "member, old, new, expected",
    [
        (
            PLANT_SSV,
            '<ssv:Real value="7.5e-05" />',
            '<ssv:Real value="abc" />',
            "parameter m: 'abc' is not a valid Real",
        ),
        (
            PLANT_SSV,
            '<ssv:Real value="7.5e-05" />',
            '<ssv:Real value="inf" />',
            "parameter m: 'inf' is not a valid Real",
        ),
        (PLANT_SSV, '<ssv:Real value="7.5e-05" />', "<ssv:Real />", "parameter m: None is not a valid Real"),
        (PLANT_SSV, '<ssv:Real value="7.5e-05" />', "", "parameter m: 0 value elements, expected exactly one"),
        (
            PLANT_SSV,
            '<ssv:Real value="7.5e-05" />',
            '<ssv:Real value="7.5e-05" /><ssv:Real value="1.0" />',
            "parameter m: 2 value elements, expected exactly one",
        ),
        (
            PLANT_SSV,
            '<ssv:Real value="7.5e-05" />',
            '<ssv:Enumeration value="7" />',
            "parameter m: ssv:Enumeration values are not supported",
        ),
        (PLANT_SSV, '<ssv:Parameter name="m">', "<ssv:Parameter>", "a parameter has no name"),
        (PLANT_SSV, '<ssv:Parameter name="J1">', '<ssv:Parameter name="m">', "parameter m is given twice"),
        (PLANT_SSV, "<ssv:Parameters>", "<ssv:Parameters><oops>", "not well-formed XML"),
        (PLANT_SSV, "<ssv:ParameterSet ", "<ssv:ParameterSets ", "not well-formed XML"),
        (
            "parameters/robobee-hover/actuation.ssv",
            '<ssv:Integer value="1" />',
            '<ssv:Integer value="1.5" />',
            "parameter saturation_mode: '1.5' is not a valid Integer",
        ),
    ],
)
def test_a_parameter_has_a_name_and_one_value_that_parses(build_dir, tmp_path, member, old, new, expected):
    archive = edited(build_dir, tmp_path, member, old, new)
    message = refused(archive, tmp_path / "work")
    assert message.startswith(f"{archive}: member {member}: ") and expected in message, message


def test_a_bad_parameter_value_is_named_exactly(build_dir, tmp_path, capsys):
    archive = edited(
        build_dir,
        tmp_path,
        PLANT_SSV,
        '<ssv:Real value="7.5e-05" />',
        '<ssv:Real value="abc" />',
        name="robobee-hover.ssp",
    )
    message = f"{archive}: member {PLANT_SSV}: parameter m: 'abc' is not a valid Real"
    assert refused(archive, tmp_path / "work") == message
    assert fails(capsys, archive, tmp_path, build_dir) == f"fwmav: error: {message}"


# -- the members of the zip ---------------------------------------------------------------
def _link(name, target):
    info = zipfile.ZipInfo(name)
    info.external_attr = 0o120777 << 16
    return info, target


BAD_MEMBERS = {
    "../escaped.txt": ("../escaped.txt", b"x"),
    "../../escaped.txt": ("../../escaped.txt", b"x"),
    "inner ..": ("resources/../../escaped.txt", b"x"),
    "absolute": ("{tmp}/escaped.txt", b"x"),
    "backslash": ("..\\escaped.txt", b"x"),
    "symlink": ("resources/link", None),
}


def _bad_zip(path, case, tmp_path, first=None):
    name, data = BAD_MEMBERS[case]
    name = name.replace("{tmp}", str(tmp_path))
    members = dict(first or {})
    members[name] = _link(name, str(tmp_path.parent)) if data is None else data
    members["last.txt"] = b"y"
    return zip_of(path, members), name


def _nothing_escaped(tmp_path, folder, archive):
    assert not (tmp_path / "escaped.txt").exists() and not (tmp_path.parent / "escaped.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted({archive.name, folder.name})
    assert files_under(folder) == []  # every member is checked before any is written


@pytest.mark.parametrize("case", BAD_MEMBERS)
def test_an_archive_member_outside_the_folder_or_a_link_is_refused_and_nothing_is_written(tmp_path, case):
    archive, name = _bad_zip(tmp_path / "evil.ssp", case, tmp_path, {SSD: b"<x/>"})
    folder = tmp_path / "folder"
    with pytest.raises(SspError) as caught:
        extract_archive(relative(archive), folder)
    message = str(caught.value)
    assert message.startswith(f"{relative(archive)}: member {name} "), message
    assert ("symbolic link" if case == "symlink" else "would be extracted outside the folder") in message
    _nothing_escaped(tmp_path, folder, archive)


@pytest.mark.parametrize("case", BAD_MEMBERS)
def test_an_fmu_member_outside_the_folder_or_a_link_is_refused_and_nothing_is_written(tmp_path, case):
    fmu, name = _bad_zip(tmp_path / "Evil.fmu", case, tmp_path, {"modelDescription.xml": b"<x/>"})
    folder = tmp_path / "fmu0"
    with pytest.raises(SspError) as caught:
        extract_fmu(fmu, folder, "evil.ssp: member resources/Evil.fmu")
    message = str(caught.value)
    assert message.startswith(f"evil.ssp: member resources/Evil.fmu: member {name} "), message
    _nothing_escaped(tmp_path, folder, fmu)


def test_a_traversal_member_is_refused_by_the_command_line(build_dir, tmp_path, capsys):
    archive, _ = _bad_zip(tmp_path / "evil.ssp", "../../escaped.txt", tmp_path, {SSD: b"<x/>"})
    err = fails(capsys, relative(archive), tmp_path, build_dir)
    assert "member ../../escaped.txt would be extracted outside the folder" in err
    assert not (tmp_path.parent / "escaped.txt").exists()


def test_a_member_twice_is_refused(tmp_path):
    archive = tmp_path / "twice.ssp"
    with zipfile.ZipFile(archive, "w") as z, pytest.warns(UserWarning):
        z.writestr(SSD, b"<x/>")
        z.writestr(SSD, b"<y/>")
    with pytest.raises(SspError, match=f"{archive}: member {SSD} appears twice"):
        extract_archive(archive, tmp_path / "folder")


def test_an_fmu_without_a_model_description_is_refused(tmp_path):
    fmu = zip_of(tmp_path / "Empty.fmu", {"resources/x.txt": b"x"})
    with pytest.raises(SspError, match="^plant: no modelDescription.xml at its top level$"):
        extract_fmu(fmu, tmp_path / "fmu0", "plant")


def test_a_corrupt_fmu_names_the_archive_and_the_member(build_dir, tmp_path):
    archive = edited(build_dir, tmp_path, "resources/Plant.fmu", None, "garbage")
    system = open_system(archive, tmp_path / "work")
    plant = system.components[0]
    with pytest.raises(SspError) as caught:
        extract_fmu(plant.fmu, tmp_path / "work" / "fmu0", plant.fmu_label)
    assert str(caught.value).startswith(f"{archive}: member resources/Plant.fmu: not a valid FMU")


# -- the limits ---------------------------------------------------------------------------
MIB = 1 << 20


def test_a_member_over_the_size_limit_is_refused_before_it_is_read(tmp_path, monkeypatch):
    monkeypatch.setattr(zips, "MAX_MEMBER_BYTES", 64 * 1024)
    archive = zip_of(tmp_path / "big.ssp", {SSD: b"<x/>", "resources/Big.fmu": bytes(MIB)})
    folder = tmp_path / "folder"
    with pytest.raises(SspError) as caught:
        extract_archive(archive, folder)
    assert str(caught.value) == f"{archive}: member resources/Big.fmu: {MIB} bytes, more than the limit of 65536"
    assert files_under(folder) == []


def test_a_member_whose_header_understates_its_size_is_cut_at_that_size(tmp_path, monkeypatch):
    """The sizes are counted on the bytes read: a member that declares 1000 bytes yields no more."""
    monkeypatch.setattr(zips, "MAX_MEMBER_BYTES", 64 * 1024)
    archive = zip_of(tmp_path / "liar.ssp", {SSD: b"<x/>", "resources/Big.fmu": bytes(MIB)})
    data = bytearray(archive.read_bytes())
    with zipfile.ZipFile(archive) as z:
        info = z.getinfo("resources/Big.fmu")
    local = info.header_offset
    assert data[local : local + 4] == b"PK\x03\x04"
    data[local + 22 : local + 26] = (1000).to_bytes(4, "little")
    central = data.rindex(b"resources/Big.fmu") - 46  # its central directory entry
    assert data[central : central + 4] == b"PK\x01\x02"
    data[central + 24 : central + 28] = (1000).to_bytes(4, "little")
    archive.write_bytes(bytes(data))
    folder = tmp_path / "folder"
    with pytest.raises(SspError) as caught:
        extract_archive(archive, folder)
    assert str(caught.value).startswith(f"{archive}: member resources/Big.fmu cannot be extracted (Bad CRC-32")
    assert not (folder / "resources" / "Big.fmu").exists()


def test_the_members_together_over_the_total_limit_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(zips, "MAX_TOTAL_BYTES", 3 * MIB // 2)
    archive = zip_of(tmp_path / "two.ssp", {SSD: b"<x/>", "resources/A.fmu": bytes(MIB), "resources/B.fmu": bytes(MIB)})
    with pytest.raises(SspError, match=re.escape(f"{archive}: {2 * MIB + 4} bytes in all, more than the limit of")):
        extract_archive(archive, tmp_path / "folder")
    assert files_under(tmp_path / "folder") == []


def test_too_many_members_are_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(zips, "MAX_MEMBERS", 3)
    archive = zip_of(tmp_path / "many.ssp", {f"m{i}": b"" for i in range(4)})
    with pytest.raises(SspError, match=re.escape(f"{archive}: 4 members, more than the limit of 3")):
        extract_archive(archive, tmp_path / "folder")


def test_an_xml_member_over_its_limit_is_refused(build_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(zips, "MAX_XML_BYTES", 4096)
    archive = relative(original(build_dir))
    message = refused(archive, tmp_path / "work")
    assert re.fullmatch(rf"{re.escape(str(archive))}: member {SSD}: \d+ bytes, more than the limit of 4096", message)
    fmu = zip_of(tmp_path / "Big.fmu", {"modelDescription.xml": b" " * 5000})
    with pytest.raises(SspError, match="^plant: member modelDescription.xml: 5000 bytes, more than the limit of 4096$"):
        extract_fmu(fmu, tmp_path / "fmu0", "plant")


# -- repack -------------------------------------------------------------------------------
def test_repack_changes_the_bound_values_and_keeps_every_other_member(build_dir, tmp_path):
    source = original(build_dir)
    target = repack(
        source, tmp_path / "repacked.ssp", {"plant.m": 8e-5, "actuation.saturation_mode": 0}, {"mocap": 0.004}
    )
    with zipfile.ZipFile(source) as a, zipfile.ZipFile(target) as b:
        assert a.namelist() == b.namelist()
        for name in a.namelist():
            if name not in (SSD, PLANT_SSV, "parameters/robobee-hover/actuation.ssv"):
                assert a.read(name) == b.read(name), name  # the FMUs, the other .ssv: byte for byte
    system = open_system(target, tmp_path / "work")
    by_name = {c.name: c for c in system.components}
    assert by_name["plant"].parameters["m"] == ("Real", 8e-5)
    assert by_name["actuation"].parameters["saturation_mode"] == ("Integer", 0)
    assert by_name["mocap"].step_size == 0.004 and by_name["plant"].step_size == 0.0005


def test_repack_refuses_an_xml_member_over_its_limit(build_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(zips, "MAX_XML_BYTES", 4096)
    with pytest.raises(SspError, match=rf"member {SSD}: \d+ bytes, more than the limit of 4096$"):
        repack(original(build_dir), tmp_path / "repacked.ssp", {"plant.m": 8e-5})
    assert not (tmp_path / "repacked.ssp").exists()


def test_repack_refuses_an_fmu_over_the_member_limit(build_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(zips, "MAX_MEMBER_BYTES", 100_000)
    with pytest.raises(SspError, match=r"member resources/Plant.fmu: \d+ bytes, more than the limit of 100000$"):
        repack(original(build_dir), tmp_path / "repacked.ssp", {"plant.m": 8e-5})


def test_repack_refuses_a_traversal_member(tmp_path):
    archive, _ = _bad_zip(tmp_path / "evil.ssp", "../../escaped.txt", tmp_path, {SSD: b"<x/>"})
    with pytest.raises(SspError, match="member ../../escaped.txt would be extracted outside the folder"):
        repack(archive, tmp_path / "repacked.ssp", {"plant.m": 1})


def test_repack_refuses_an_unknown_parameter_by_name(build_dir, tmp_path):
    with pytest.raises(SspError, match='component plant has no parameter "m\']" in its parameter set'):
        repack(original(build_dir), tmp_path / "repacked.ssp", {"plant.m']": 1})
