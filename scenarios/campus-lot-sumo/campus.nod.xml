<nodes>
    <node id="road" x="0" y="0"/>
    <node id="lot" x="150" y="0"/>
</nodes>
