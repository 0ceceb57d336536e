"""Print the action layout of every registered CPG robot as Markdown tables (docs/robots.md).

python docs/figures/action_tables.py
"""

from __future__ import annotations

import gymnasium as gym

import cpg_env


def action_table(env_id: str) -> str:
    """A heading and the Markdown table of one robot's action: index, meaning, range, unit."""
    env = gym.make(env_id)
    mode, layout = env.get_wrapper_attr("mode"), env.get_wrapper_attr("action_layout")
    channels, pairs = env.get_wrapper_attr("channels"), env.get_wrapper_attr("cpg").pairs
    angle = "rad" if mode == "position" else "x half ctrlrange"
    unit = {"amplitude": angle, "offset": angle, "frequency": "Hz", "phase_shift": "rad"}
    fixed = sorted(set(cpg_env.wrappers.PARAMETERS) - {block.name for block in layout})
    lines = [
        f"#### `{env_id}`: {mode} mode, action {env.action_space.shape[0]}, observation "
        f"{env.observation_space.shape[0]}, raw twin `{cpg_env.RAW_TWIN[env_id]}`"
        + (f", fixed {', '.join(fixed)}" if fixed else ""),
        "",
        "| index | action | range | unit |",
        "| --- | --- | --- | --- |",
    ]
    for name, start, size, low, high in layout:
        for i in range(size):
            if name == "frequency":
                what = "frequency, all channels" if size == 1 else f"frequency of {channels[i]}"
            elif name == "phase_shift":
                what = f"phase shift phi({channels[pairs[i][0]]}) - phi({channels[pairs[i][1]]})"
            else:
                what = f"{name} of {channels[i]}"
            index = start + i
            lines.append(f"| {index} | {what} | [{low[i]:.3g}, {high[i]:.3g}] | {unit[name]} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print("\n\n".join(action_table(env_id) for env_id in cpg_env.ENV_IDS))
