"""The command-line apps (morph-run, morph-sweep, morph-bench) and their
figures, statistics and files, kept apart from the task library.

The library (`morph_tasks` at the top level) never imports this package.
Each app defines its flags when it starts, so every module here can be
imported together in one process.
"""
