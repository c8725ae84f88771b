<?xml version="1.0" encoding="UTF-8"?>

<!-- generated on 2026-12-12T10:16:30.132098+00:00 by Eclipse SUMO netconvert 1.28.0
<netconvertConfiguration xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/netconvertConfiguration.xsd">

    <input>
        <node-files value="campus.nod.xml"/>
        <edge-files value="campus.edg.xml"/>
    </input>

    <output>
        <output-file value="campus.net.xml"/>
        <output.street-names value="false"/>
    </output>

    <junctions>
        <no-turnarounds value="true"/>
    </junctions>

</netconvertConfiguration>
-->

<net version="1.20" junctionCornerDetail="5" limitTurnSpeed="5.50" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://sumo.dlr.de/xsd/net_file.xsd">

    <location netOffset="0.00,0.00" convBoundary="0.00,0.00,150.00,0.00" origBoundary="0.00,0.00,150.00,0.00" projParameter="!"/>

    <edge id=":entry.102_0" function="internal">
        <lane id=":entry.102_0_0" index="0" speed="5.96" length="0.10" shape="102.00,-1.60 102.00,-1.60"/>
    </edge>
    <edge id=":entry.98_0" function="internal">
        <lane id=":entry.98_0_0" index="0" speed="5.96" length="0.10" shape="98.00,-1.60 98.00,-1.60"/>
    </edge>
    <edge id=":exit.48_0" function="internal">
        <lane id=":exit.48_0_0" index="0" speed="5.96" length="0.10" shape="102.00,1.60 102.00,1.60"/>
    </edge>
    <edge id=":exit.52_0" function="internal">
        <lane id=":exit.52_0_0" index="0" speed="5.96" length="0.10" shape="98.00,1.60 98.00,1.60"/>
    </edge>

    <edge id="entry" from="road" to="entry.98" priority="-1">
        <lane id="entry_0" index="0" speed="8.33" length="98.00" shape="0.00,-1.60 98.00,-1.60"/>
    </edge>
    <edge id="entry.102" from="entry.102" to="lot" priority="-1">
        <lane id="entry.102_0" index="0" speed="8.33" length="48.00" shape="102.00,-1.60 150.00,-1.60"/>
    </edge>
    <edge id="entry.98" from="entry.98" to="entry.102" priority="-1">
        <lane id="entry.98_0" index="0" speed="3.60" length="4.00" shape="98.00,-1.60 102.00,-1.60"/>
    </edge>
    <edge id="exit" from="lot" to="exit.48" priority="-1">
        <lane id="exit_0" index="0" speed="8.33" length="48.00" shape="150.00,1.60 102.00,1.60"/>
    </edge>
    <edge id="exit.48" from="exit.48" to="exit.52" priority="-1">
        <lane id="exit.48_0" index="0" speed="3.60" length="4.00" shape="102.00,1.60 98.00,1.60"/>
    </edge>
    <edge id="exit.52" from="exit.52" to="road" priority="-1">
        <lane id="exit.52_0" index="0" speed="8.33" length="98.00" shape="98.00,1.60 0.00,1.60"/>
    </edge>

    <junction id="entry.102" type="priority" x="102.00" y="0.00" incLanes="entry.98_0" intLanes=":entry.102_0_0" shape="102.00,0.00 102.00,-3.20 102.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="entry.98" type="priority" x="98.00" y="0.00" incLanes="entry_0" intLanes=":entry.98_0_0" shape="98.00,0.00 98.00,-3.20 98.00,0.00">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="exit.48" type="priority" x="102.00" y="0.00" incLanes="exit_0" intLanes=":exit.48_0_0" shape="102.00,3.20 102.00,0.00 102.00,3.20">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="exit.52" type="priority" x="98.00" y="0.00" incLanes="exit.48_0" intLanes=":exit.52_0_0" shape="98.00,3.20 98.00,0.00 98.00,3.20">
        <request index="0" response="0" foes="0" cont="0"/>
    </junction>
    <junction id="lot" type="dead_end" x="150.00" y="0.00" incLanes="entry.102_0" intLanes="" shape="150.00,0.00 150.00,-3.20 150.00,0.00"/>
    <junction id="road" type="dead_end" x="0.00" y="0.00" incLanes="exit.52_0" intLanes="" shape="0.00,0.00 0.00,3.20 0.00,0.00"/>

    <connection from="entry" to="entry.98" fromLane="0" toLane="0" via=":entry.98_0_0" dir="s" state="M"/>
    <connection from="entry.98" to="entry.102" fromLane="0" toLane="0" via=":entry.102_0_0" dir="s" state="M"/>
    <connection from="exit" to="exit.48" fromLane="0" toLane="0" via=":exit.48_0_0" dir="s" state="M"/>
    <connection from="exit.48" to="exit.52" fromLane="0" toLane="0" via=":exit.52_0_0" dir="s" state="M"/>

    <connection from=":entry.102_0" to="entry.102" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":entry.98_0" to="entry.98" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":exit.48_0" to="exit.48" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":exit.52_0" to="exit.52" fromLane="0" toLane="0" dir="s" state="M"/>

</net>
