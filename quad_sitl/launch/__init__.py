"""The quad-sitl launcher: start the node graph as processes, watch it, collect what it says."""
