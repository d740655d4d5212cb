"""recover: a bag whose writer was killed by SIGKILL, made whole again; and what is not
a bag refused in one line."""

import signal
import subprocess
import sys
import textwrap

from formation_trials.programs import analyze as analyze_program, recover
from formation_tools.bag import bag_contents
from trial_checks import read_ros2_messages


WRITER = textwrap.dedent('''
    import sys, time
    from formation_tools.bag import BagWriter
    writer = BagWriter(sys.argv[1])
    writer.add_topic('/counter', 'std_msgs/msg/String')
    sent = 0
    while True:
        for _ in range(50):
            writer.write_text('/counter', time.time_ns(), str(sent))
            sent += 1
        writer.flush()
        print(sent, flush=True)
        time.sleep(0.05)
''')


def test_bag_of_a_writer_killed_by_sigkill_is_recovered(tmp_path):
    """Everything flushed before the SIGKILL is in the recovered bag, which rosbags and
    the independent reader open; the unfinished bag itself is refused with advice."""
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag)], stdout=subprocess.PIPE,
                            text=True)
    try:
        flushed = 0
        while flushed < 500:
            flushed = int(proc.stdout.readline())
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert not (bag / 'metadata.yaml').exists()
    assert analyze_program.main([str(bag), '--out', str(tmp_path / 'a')]) == 2

    assert recover.main([str(bag)]) == 0
    recovered = tmp_path / 'bag.recovered'
    contents = bag_contents(recovered)
    kept = contents.topics['/counter'][1]
    assert kept >= flushed
    values = [int(m.data) for _, m in read_ros2_messages(recovered / 'bag.recovered.mcap')]
    assert values == list(range(kept))


def test_recover_refuses_what_is_not_mcap(tmp_path, capsys):
    noise = tmp_path / 'noise'
    noise.mkdir()
    (noise / 'noise.mcap').write_bytes(b'\x00' * 100)
    assert recover.main([str(noise)]) == 2
    assert recover.main([str(tmp_path / 'absent')]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith('recover: ') for line in lines)
