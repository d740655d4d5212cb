"""What a bag holds, in lines as ``ros2 bag info`` prints them: :func:`describe`.

Topics with their types and message counts, the receive-time span, and the
scenario and mode the bag carries. The command line is
:mod:`formation_tools.programs.baginfo`.
"""

import json

from formation_common.bounded_yaml import YamlError, load_yaml_text
from formation_tools.bag import PROVENANCE_TOPIC, SCENARIO_TOPIC


def describe(contents):
    """Lines describing :class:`~formation_tools.bag.BagContents`."""
    total = sum(count for _, count in contents.topics.values())
    span = max(0, contents.end_ns - contents.start_ns) * 1e-9 if total else 0.0
    lines = [f'bag:      {contents.path}', f'messages: {total} over {span:.3f} s of receive time']
    if SCENARIO_TOPIC in contents.texts:
        try:
            scenario = load_yaml_text(contents.texts[SCENARIO_TOPIC], SCENARIO_TOPIC) or {}
        except YamlError as err:
            scenario = {'name': f'unreadable ({err})'}
        if not isinstance(scenario, dict):
            scenario = {}
        lines.append(f'scenario: {scenario.get("name", "?")}, {len(scenario.get("robots", []))} '
                     f'robots, {scenario.get("duration_s", "?")} s')
    if PROVENANCE_TOPIC in contents.texts:
        provenance = json.loads(contents.texts[PROVENANCE_TOPIC])
        lines.append(f'mode:     {provenance.get("mode")}, commit {provenance.get("commit")}')
    width = max(len(topic) for topic in contents.topics) if contents.topics else 0
    lines += [f'  {topic:<{width}}  {kind:<36}  {count}'
              for topic, (kind, count) in sorted(contents.topics.items())]
    return lines
