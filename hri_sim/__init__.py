"""hri_sim: Fourier tags and an underwater diver-to-robot simulator built on MuJoCo.

One sub-package per stage of the data flow, camera to command (README, *The two commands*, and
``hri-sim --help`` for the command line):

* :mod:`hri_sim.tags`: the tag family, rendering, printing, the detector and decoder.
* :mod:`hri_sim.water`: underwater image formation and the Jerlov water presets.
* :mod:`hri_sim.world`: the MuJoCo scene (robot, diver, cards, markers), its physics and cameras.
* :mod:`hri_sim.perception`: detections to tracks, fused bits, accepted values and tag poses.
* :mod:`hri_sim.language`: the gesture language's tokens, sentences and their commands.
* :mod:`hri_sim.control`: the controller that carries the commands out with the thrusters.
* :mod:`hri_sim.scenario`: scenario files, the headless episode runner, its report and video.
* :mod:`hri_sim.envs`: the Gymnasium environments and their policies.
* :mod:`hri_sim.bench`: the benchmarks.
"""
__version__ = "0.1.0"

# Gymnasium ids (hri_sim/TagApproach-v0, hri_sim/DiverCommand-v0) are registered on import with
# entry-point strings: nothing of MuJoCo or OpenGL loads until an environment is made.
from hri_sim.envs import register_envs as _register_envs

_register_envs()
