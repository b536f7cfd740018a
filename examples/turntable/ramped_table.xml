<!--
  The spinning-up turntable: the turntable of turntable.xml, included as it is (the single
  source of every physical parameter), with a marker that tells the ramped_table system's
  files from the turntable's: recognition by names (ramped_table_system.py requires the text
  element below besides the table's actuator; the turntable system does not, and its own
  files lack it).
-->
<mujoco model="ramped_table">
  <include file="turntable.xml"/>
  <custom>
    <text name="ramped_table" data="the turntable with its rate ramped: a moving constraint"/>
  </custom>
</mujoco>
