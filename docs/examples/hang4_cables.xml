<?xml version="1.0" encoding="utf-8"?>
<cables default_cable_set="main">
  <cable_set id="main">
    <cable_ideal name="cable 1" attachment_reference="joint">
      <properties><force_min>0.5</force_min><force_max>30</force_max></properties>
      <attachments><attachment><link>0</link><location>-0.4 -0.3 2.0</location></attachment><attachment><link>1</link><location>0 0 0</location></attachment></attachments>
    </cable_ideal>
    <cable_ideal name="cable 2" attachment_reference="joint">
      <properties><force_min>0.5</force_min><force_max>30</force_max></properties>
      <attachments><attachment><link>0</link><location>0.4 -0.3 2.0</location></attachment><attachment><link>1</link><location>0 0 0</location></attachment></attachments>
    </cable_ideal>
    <cable_ideal name="cable 3" attachment_reference="joint">
      <properties><force_min>0.5</force_min><force_max>30</force_max></properties>
      <attachments><attachment><link>0</link><location>0.4 0.3 2.0</location></attachment><attachment><link>1</link><location>0 0 0</location></attachment></attachments>
    </cable_ideal>
    <cable_ideal name="cable 4" attachment_reference="joint">
      <properties><force_min>0.5</force_min><force_max>30</force_max></properties>
      <attachments><attachment><link>0</link><location>-0.4 0.3 2.0</location></attachment><attachment><link>1</link><location>0 0 0</location></attachment></attachments>
    </cable_ideal>
  </cable_set>
</cables>
