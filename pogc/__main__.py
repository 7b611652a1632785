from pogc.front.launch import entry_point

entry_point()
