string originator    # who sent the command (node name)
string description   # free text
float32 qos          # channel health, 0..1 (1 = healthy)
