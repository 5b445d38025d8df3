"""The streamer's corrections of lines the face read wrong (issue 22): each channel's table
and how it moves a reading (:mod:`.table`), the files in the config folder (:mod:`.files`),
a reading with its channel's corrections applied (:mod:`.apply`), and the desk the engine and
the sources share (:mod:`.desk`: who may correct what, rates, the recent lines)."""
