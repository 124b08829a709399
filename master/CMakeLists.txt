# The master side. Each folder is one concept and one library; a folder depends only on
# those listed before it (and on common/ and proto/). Nothing here includes worker/.
add_subdirectory(archive)   # the archive, its cells, metrics, candidate batches
add_subdirectory(emitters)  # ask/tell algorithms and what they share
add_subdirectory(plot)      # cairo pictures (the only drawing code)
add_subdirectory(run)       # one run: experiment, scheduler, master loop, checkpoints; qd-master
add_subdirectory(tools)     # operator programs: qd-archive, qd-top, qd-log
