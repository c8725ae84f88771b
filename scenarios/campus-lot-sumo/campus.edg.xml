<edges>
    <edge id="entry" from="road" to="lot" numLanes="1" speed="8.33">
        <split pos="98" speed="3.6"/>
        <split pos="102" speed="8.33"/>
    </edge>
    <edge id="exit" from="lot" to="road" numLanes="1" speed="8.33">
        <split pos="48" speed="3.6"/>
        <split pos="52" speed="8.33"/>
    </edge>
</edges>
