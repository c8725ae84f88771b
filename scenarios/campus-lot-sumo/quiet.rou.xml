<routes>
    <vTypeDistribution id="mix">
        <vType id="small" vClass="passenger" length="3.8" mass="950" probability="0.04"/>
        <vType id="sedan" vClass="passenger" length="4.6" mass="1200" probability="0.42"/>
        <vType id="midsize" vClass="passenger" length="4.9" mass="1450" probability="0.20"/>
        <vType id="suv" vClass="passenger" length="4.8" mass="1800" guiShape="passenger/van" probability="0.22"/>
        <vType id="pickup" vClass="passenger" length="5.6" mass="2100" guiShape="delivery" probability="0.10"/>
        <vType id="moto" vClass="motorcycle" length="2.2" probability="0.02"/>
    </vTypeDistribution>
    <route id="in" edges="entry entry.98 entry.102"/>
    <route id="out" edges="exit exit.48 exit.52"/>
    <flow id="in_00" type="mix" route="in" begin="0" end="3600" period="exp(0.00001089)" departSpeed="max"/>
    <flow id="out_00" type="mix" route="out" begin="0" end="3600" period="exp(0.00001089)" departSpeed="max"/>
    <flow id="in_05" type="mix" route="in" begin="18000" end="21600" period="exp(0.00001089)" departSpeed="max"/>
    <flow id="out_05" type="mix" route="out" begin="18000" end="21600" period="exp(0.00001089)" departSpeed="max"/>
    <flow id="in_06" type="mix" route="in" begin="21600" end="25200" period="exp(0.00003268)" departSpeed="max"/>
    <flow id="out_06" type="mix" route="out" begin="21600" end="25200" period="exp(0.00003268)" departSpeed="max"/>
    <flow id="in_07" type="mix" route="in" begin="25200" end="28800" period="exp(0.00008715)" departSpeed="max"/>
    <flow id="out_07" type="mix" route="out" begin="25200" end="28800" period="exp(0.00008715)" departSpeed="max"/>
    <flow id="in_08" type="mix" route="in" begin="28800" end="32400" period="exp(0.00016340)" departSpeed="max"/>
    <flow id="out_08" type="mix" route="out" begin="28800" end="32400" period="exp(0.00016340)" departSpeed="max"/>
    <flow id="in_09" type="mix" route="in" begin="32400" end="36000" period="exp(0.00027233)" departSpeed="max"/>
    <flow id="out_09" type="mix" route="out" begin="32400" end="36000" period="exp(0.00027233)" departSpeed="max"/>
    <flow id="in_10" type="mix" route="in" begin="36000" end="39600" period="exp(0.00038126)" departSpeed="max"/>
    <flow id="out_10" type="mix" route="out" begin="36000" end="39600" period="exp(0.00038126)" departSpeed="max"/>
    <flow id="in_11" type="mix" route="in" begin="39600" end="43200" period="exp(0.00043573)" departSpeed="max"/>
    <flow id="out_11" type="mix" route="out" begin="39600" end="43200" period="exp(0.00043573)" departSpeed="max"/>
    <flow id="in_12" type="mix" route="in" begin="43200" end="46800" period="exp(0.00043573)" departSpeed="max"/>
    <flow id="out_12" type="mix" route="out" begin="43200" end="46800" period="exp(0.00043573)" departSpeed="max"/>
    <flow id="in_13" type="mix" route="in" begin="46800" end="50400" period="exp(0.00043573)" departSpeed="max"/>
    <flow id="out_13" type="mix" route="out" begin="46800" end="50400" period="exp(0.00043573)" departSpeed="max"/>
    <flow id="in_14" type="mix" route="in" begin="50400" end="54000" period="exp(0.00038126)" departSpeed="max"/>
    <flow id="out_14" type="mix" route="out" begin="50400" end="54000" period="exp(0.00038126)" departSpeed="max"/>
    <flow id="in_15" type="mix" route="in" begin="54000" end="57600" period="exp(0.00032680)" departSpeed="max"/>
    <flow id="out_15" type="mix" route="out" begin="54000" end="57600" period="exp(0.00032680)" departSpeed="max"/>
    <flow id="in_16" type="mix" route="in" begin="57600" end="61200" period="exp(0.00027233)" departSpeed="max"/>
    <flow id="out_16" type="mix" route="out" begin="57600" end="61200" period="exp(0.00027233)" departSpeed="max"/>
    <flow id="in_17" type="mix" route="in" begin="61200" end="64800" period="exp(0.00021786)" departSpeed="max"/>
    <flow id="out_17" type="mix" route="out" begin="61200" end="64800" period="exp(0.00021786)" departSpeed="max"/>
    <flow id="in_18" type="mix" route="in" begin="64800" end="68400" period="exp(0.00016340)" departSpeed="max"/>
    <flow id="out_18" type="mix" route="out" begin="64800" end="68400" period="exp(0.00016340)" departSpeed="max"/>
    <flow id="in_19" type="mix" route="in" begin="68400" end="72000" period="exp(0.00010893)" departSpeed="max"/>
    <flow id="out_19" type="mix" route="out" begin="68400" end="72000" period="exp(0.00010893)" departSpeed="max"/>
    <flow id="in_20" type="mix" route="in" begin="72000" end="75600" period="exp(0.00007625)" departSpeed="max"/>
    <flow id="out_20" type="mix" route="out" begin="72000" end="75600" period="exp(0.00007625)" departSpeed="max"/>
    <flow id="in_21" type="mix" route="in" begin="75600" end="79200" period="exp(0.00004357)" departSpeed="max"/>
    <flow id="out_21" type="mix" route="out" begin="75600" end="79200" period="exp(0.00004357)" departSpeed="max"/>
    <flow id="in_22" type="mix" route="in" begin="79200" end="82800" period="exp(0.00002179)" departSpeed="max"/>
    <flow id="out_22" type="mix" route="out" begin="79200" end="82800" period="exp(0.00002179)" departSpeed="max"/>
    <flow id="in_23" type="mix" route="in" begin="82800" end="86400" period="exp(0.00001089)" departSpeed="max"/>
    <flow id="out_23" type="mix" route="out" begin="82800" end="86400" period="exp(0.00001089)" departSpeed="max"/>
</routes>
