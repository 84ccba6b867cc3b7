"""The one reader without ROS: errors that name the file, storage checks, file order and log-time
order, several files, truncated files read or refused. Messages are encoded with mcap_ros2's CDR
encoder from definitions given here, so nothing below needs rclpy or message packages."""
import pytest
import yaml
from mcap_ros2._dynamic import serialize_dynamic

from cell_bag.errors import BagError, TruncatedBagError
from cell_bag.reader import bag_files, bag_info, iter_decoded, iter_messages
from cell_bag.recover import recover_bag
from cell_bag.writer import BagWriter

NOTE = "probe_msgs/msg/Note"
NOTE_DEF = "string text\nuint32 n\n"
COUNT = "probe_msgs/msg/Count"
COUNT_DEF = "int64 k\n"
_ENC = {NOTE: serialize_dynamic(NOTE, NOTE_DEF)[NOTE], COUNT: serialize_dynamic(COUNT, COUNT_DEF)[COUNT]}


def _bag(bag_dir, notes=(), counts=(), **kw):
    """``notes``: (log_time_ns, text, n); ``counts``: (log_time_ns, k); written in the order given."""
    w = BagWriter(bag_dir, **kw).open()
    w.add_topic("/note", NOTE, definition=NOTE_DEF, type_hash="")
    w.add_topic("/count", COUNT, definition=COUNT_DEF, type_hash="")
    events = [(t, "/note", _ENC[NOTE]({"text": s, "n": n})) for t, s, n in notes]
    events += [(t, "/count", _ENC[COUNT]({"k": k})) for t, k in counts]
    for t, topic, data in events:
        w.write(topic, data, t)
    return w


def test_decoded_from_the_embedded_schemas_in_either_order(tmp_path):
    bag = tmp_path / "b"
    # written out of log-time order: file order and log-time order differ
    _bag(bag, notes=[(30, "c", 3), (10, "a", 1)], counts=[(20, 7)]).close()
    by_time = [(r.topic, r.log_time_ns) for r, _ in iter_decoded(bag)]
    assert by_time == [("/note", 10), ("/count", 20), ("/note", 30)]
    in_file = [(r.topic, r.log_time_ns) for r in iter_messages(bag, log_time_order=False)]
    assert sorted(in_file, key=lambda x: x[1]) == by_time
    notes = [(m.text, m.n) for r, m in iter_decoded(bag, ["/note"])]
    assert notes == [("a", 1), ("c", 3)]
    assert {r.file for r in iter_messages(bag)} == {bag / "b_0.mcap"}


def test_several_files_keep_their_own_schema_ids(tmp_path):
    """Schema id 1 is /note's in one file and /count's in the other: decoding is per file."""
    folder = tmp_path / "split"
    one = _bag(tmp_path / "one", notes=[(1, "x", 1)])
    one.close()
    w = BagWriter(tmp_path / "two").open()
    w.add_topic("/count", COUNT, definition=COUNT_DEF, type_hash="")
    w.write("/count", _ENC[COUNT]({"k": 5}), 2)
    w.close()
    folder.mkdir()
    (tmp_path / "one" / "one_0.mcap").rename(folder / "a.mcap")
    (tmp_path / "two" / "two_0.mcap").rename(folder / "b.mcap")
    got = [(r.topic, getattr(m, "text", None) or getattr(m, "k", None)) for r, m in iter_decoded(folder)]
    assert got == [("/note", "x"), ("/count", 5)]
    assert bag_info(folder).message_count == 2


def test_errors_name_the_file(tmp_path):
    with pytest.raises(BagError, match=r"nowhere: no such file or directory"):
        bag_files(tmp_path / "nowhere")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(BagError, match=r"empty: folder holds no \.mcap file"):
        bag_files(empty)
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"definitely not an mcap file")
    with pytest.raises(BagError, match=r"junk\.mcap: not an MCAP file"):
        list(iter_messages(junk))
    with pytest.raises(BagError, match=r"junk\.mcap: not an MCAP file"):
        bag_info(junk)
    err = pytest.raises(BagError, bag_files, empty).value
    assert err.path == str(empty) and err.topic is None


def test_metadata_yaml_is_checked(tmp_path):
    bag = tmp_path / "meta"
    _bag(bag, notes=[(1, "x", 1)]).close()
    meta = bag / "metadata.yaml"
    doc = yaml.safe_load(meta.read_text())
    doc["rosbag2_bagfile_information"]["storage_identifier"] = "sqlite3"
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match=r"meta: storage 'sqlite3' is not supported \(only MCAP\)"):
        bag_info(bag)
    doc["rosbag2_bagfile_information"]["storage_identifier"] = "mcap"
    doc["rosbag2_bagfile_information"]["relative_file_paths"] = ["gone_0.mcap"]
    meta.write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match=r"metadata\.yaml: lists files that do not exist: .*gone_0\.mcap"):
        list(iter_messages(bag))
    meta.write_text("rosbag2_bagfile_information: [unclosed")
    with pytest.raises(BagError, match=r"metadata\.yaml: not valid YAML"):
        bag_files(bag)


def test_a_truncated_file_is_refused_or_read_with_a_note(tmp_path):
    bag = tmp_path / "cut"
    w = _bag(bag, notes=[(i, "n", i) for i in range(200)], chunk_size=512)
    w.flush()
    data = w.mcap_path.read_bytes()
    w.close()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.raises(TruncatedBagError, match=r"cut\.mcap: .*cell-bag recover"):
        list(iter_messages(cut))
    problems = []
    salvaged = [m.n for _, m in iter_decoded(cut, allow_truncated=True, problems=problems)]
    assert 0 < len(salvaged) < 200 and salvaged == list(range(len(salvaged)))
    assert len(problems) == 1 and str(cut) in problems[0] and "incomplete" in problems[0]
    info = bag_info(cut)
    assert not info.complete and info.message_count == len(salvaged)
    assert recover_bag(cut, tmp_path / "whole.mcap").messages == len(salvaged)
