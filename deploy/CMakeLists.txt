# deploy/: set-up scripts, DDS profiles, shipped graphs, the process launcher fdp_launch and
# the control CLI fdp_ctl.
add_subdirectory(launcher)
add_subdirectory(ctl)
