"""A replacement position controller: here ours, with a line of its own (yours goes here)."""

from quad_control.nodes.asmc_position_node import main

if __name__ == "__main__":
    print("my_controller: flying", flush=True)
    main()
