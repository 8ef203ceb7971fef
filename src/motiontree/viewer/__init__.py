"""The Panda3D viewer: the interactive program, the tree overlay, offscreen video.

The only package that imports Panda3D. Importing it costs nothing; the modules that need
Panda3D (``app``, ``offscreen``, ...) import it themselves. ``session`` holds the interactive
state (keys, pause, camera choice, recording) around control's frame loop, without drawing.

Axes: the core is +Y up (metres, radians); Panda3D is +Z up; ``coords.to_panda`` is the one
conversion between them.
"""
