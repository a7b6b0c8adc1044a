<?xml version="1.0"?>
<package format="2">
  <name>throwing</name>
  <version>0.1.0</version>
  <description>Models of the AI Memo 1006 ball-throwing robot: the arm's last link, the ball and the target plate.</description>
  <maintainer email="dev@example.com">throwing developers</maintainer>
  <license>MIT</license>
</package>
