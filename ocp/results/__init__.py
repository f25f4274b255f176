"""What a method's answer becomes: the frozen :class:`~ocp.results.nominal.Nominal`, its named
columns and the independent equilibrium check every nominal passes (:mod:`ocp.results.acceptance`),
and result folders as a checked trust boundary (read only as their manifest lists, written
privately and swapped in: :mod:`ocp.results.folder_reader`, :mod:`ocp.results.runfolder`)."""
